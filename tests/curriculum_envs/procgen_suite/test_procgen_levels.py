"""Level generation: seed jumps, measured θ, determinism, Leaper's and Maze's interventions."""

from __future__ import annotations

import dataclasses
import itertools
import struct

import numpy as np
import pytest

pytest.importorskip("procgen")

from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND  # noqa: E402
from curriculum_envs.procgen_suite import codec, validation  # noqa: E402
from curriculum_envs.procgen_suite.codec import ProcgenStateError, decode  # noqa: E402
from curriculum_envs.procgen_suite.games import GAME_SPECS, LEAPER, MAZE  # noqa: E402
from curriculum_envs.procgen_suite.games import leaper as leaper_game  # noqa: E402
from curriculum_envs.procgen_suite.games import maze as maze_game  # noqa: E402
from curriculum_envs.procgen_suite.levels import GameSpec, LevelGenerator, SeedJumper, load_state  # noqa: E402


@pytest.fixture(scope="module")
def generators():
    gens = {
        (spec.name, mode): LevelGenerator(spec, mode, cache_size=0)
        for spec in (LEAPER, MAZE)
        for mode in ("easy", "hard")
    }
    yield gens
    for gen in gens.values():
        gen.close()


def _all_tasks(space):
    return list(itertools.product(*[range(int(a.low), int(a.high) + 1) for a in space.axes]))


@pytest.mark.parametrize("game", codec.GAMES)
def test_seed_jump_replays_a_fresh_env_of_that_seed(game):
    """Jump + stale fixes, loaded into another env, plays step for step like start_level=S."""
    from procgen import ProcgenGym3Env

    for mode in ("easy", "hard"):
        jumper = SeedJumper(game, mode)
        play = ProcgenGym3Env(num=1, env_name=game, distribution_mode=mode, num_threads=0)
        for seed in (777, 2**31 - 2):
            load_state(play, 0, jumper.vanilla(seed), game=game)
            fresh = ProcgenGym3Env(
                num=1, env_name=game, distribution_mode=mode, start_level=seed, num_levels=1, num_threads=0
            )
            assert np.array_equal(play.observe()[1]["rgb"], fresh.observe()[1]["rgb"])
            rng = np.random.default_rng(seed)
            for step in range(40):
                action = rng.integers(0, 15, size=1).astype(np.int32)
                play.act(action)
                fresh.act(action)
                (r1, o1, f1), (r2, o2, f2) = play.observe(), fresh.observe()
                assert r1[0] == r2[0] and f1[0] == f2[0], f"{game}/{mode}/{seed}: step {step} differs"
                if f1[0]:
                    break  # the next levels differ by design (seed bookkeeping of the template)
                assert np.array_equal(o1["rgb"], o2["rgb"]), f"{game}/{mode}/{seed}: frame {step} differs"
            fresh.close()
        play.close()
        jumper.close()


@pytest.mark.parametrize(
    "name, mode, seeds", [("Leaper", "easy", 4), ("Leaper", "hard", 2), ("Maze", "easy", 4), ("Maze", "hard", 2)]
)
def test_measured_task_equals_the_request(generators, name, mode, seeds):
    gen = generators[(name, mode)]
    for theta in _all_tasks(gen.task_space):
        for seed in range(seeds):
            level = gen.make(theta, level_seed=1000 * seed + 17)
            assert level.measured_task.tolist() == list(map(float, theta))
            state = validation.validate(decode(level.state), game=gen.spec.game)
            assert state.header.done == 1 and state.header.episodes_remaining == 0
            assert gen.spec.measure(state).tolist() == list(map(float, theta))


def test_same_task_and_seed_give_identical_bytes(generators):
    for (name, mode), gen in generators.items():
        other = LevelGenerator(gen.spec, mode, cache_size=0)
        theta = gen.task_space.high
        for seed in (0, 5, 2**40 + 3):
            a, b = gen.make(theta, seed), other.make(theta, seed)
            assert a.state == b.state, f"{name}/{mode}: (θ, {seed}) is not reproducible"
            gen.make(gen.task_space.low, seed + 1)  # history must not matter
            assert gen.make(theta, seed).state == a.state
        other.close()


def test_cache_returns_the_same_level():
    gen = LevelGenerator(MAZE, "easy", cache_size=4)
    first = gen.make([3], 9)
    jumps = gen.jumps
    assert gen.make([3], 9) is first and gen.jumps == jumps
    gen.close()


def test_leaper_edit_at_vanilla_counts_keeps_the_vanilla_level(generators):
    """The edit works on any vanilla level: asked for the counts the level has, it changes nothing."""
    gen = generators[("Leaper", "easy")]
    for seed in range(6):
        vanilla = gen.jumper.vanilla(seed)
        counts = leaper_game.measure_leaper(vanilla)
        edited = gen.jumper.vanilla(seed)
        leaper_game.intervene_leaper(edited, counts, seed, "easy")
        assert [e.astuple() for e in edited.entities] == [e.astuple() for e in vanilla.entities]
        assert np.array_equal(edited.grid.data, vanilla.grid.data)
        assert edited.tail == vanilla.tail


@pytest.mark.parametrize("mode", ["easy", "hard"])
def test_leaper_lane_counts_are_read_from_the_seed_without_a_jump(generators, mode):
    gen = generators[("Leaper", mode)]
    counts = set()
    for seed in [*range(40), *np.random.default_rng(1).integers(0, LEVEL_SEED_DRAW_BOUND, size=40).tolist()]:
        state = gen.jumper.vanilla(seed)
        jumped = (len(state.tail.road_lane_speeds), len(state.tail.water_lane_speeds))
        assert leaper_game.vanilla_lane_counts(seed, mode) == jumped, f"seed {seed}"
        counts.add(jumped)
    assert len(counts) >= 4  # the check covers several difficulties, not only empty levels


@pytest.mark.parametrize("mode", ["easy", "hard"])
def test_leaper_levels_are_built_on_vanilla_levels_without_lanes(generators, mode):
    """Every level seed's base is a lane-free vanilla level (its reset skips the lanes' pre-warm);
    the bases of different level seeds differ, and every lane of the level is drawn anew."""
    gen = generators[("Leaper", mode)]
    bases = set()
    for level_seed in range(12):
        base = leaper_game.base_seed_leaper(level_seed, mode)
        assert gen.base_seed(level_seed) == base and 0 <= base < LEVEL_SEED_DRAW_BOUND
        vanilla = gen.jumper.vanilla(base)
        assert vanilla.tail.road_lane_speeds == [] and vanilla.tail.water_lane_speeds == []
        level = gen.make(gen.task_space.high, level_seed)
        assert level.procgen_seed == base and level.level_seed == level_seed
        assert decode(level.state).header.current_level_seed == base
        bases.add(base)
    assert len(bases) == 12


def _lane_rows(state, kind):
    return [y for y in range(state.base.main_height) if np.all(state.grid.as_array()[y] == kind)]


@pytest.mark.parametrize("mode", ["easy", "hard"])
def test_leaper_layout_is_consistent(generators, mode):
    gen = generators[("Leaper", mode)]
    min_car, max_car, min_log, max_log = leaper_game._SPEEDS[mode]
    for theta in _all_tasks(gen.task_space)[::3] + [tuple(int(v) for v in gen.task_space.high)]:
        for seed in (1, 22):
            state = decode(gen.make(theta, seed).state)
            tail = state.tail
            road, water = _lane_rows(state, leaper_game.ROAD), _lane_rows(state, leaper_game.WATER)
            assert road == list(range(tail.bottom_road_y, tail.bottom_road_y + theta[0]))
            assert water == list(range(tail.bottom_water_y, tail.bottom_water_y + theta[1]))
            assert len(tail.road_lane_speeds) == theta[0] and len(tail.water_lane_speeds) == theta[1]
            assert tail.goal_y == tail.bottom_water_y + theta[1] + 1 <= state.base.main_height
            assert all(min_car - 1e-6 <= abs(v) <= max_car + 1e-6 for v in tail.road_lane_speeds)
            assert all(min_log - 1e-6 <= abs(v) <= max_log + 1e-6 for v in tail.water_lane_speeds)
            signs = np.sign(tail.water_lane_speeds)
            assert np.all(signs[1:] == -signs[:-1]), "water lanes alternate direction"
            (finish,) = state.entities_of_type(leaper_game.FINISH_LINE)
            assert finish.y == tail.goal_y - 0.5 and state.entities[-1] is finish
            for car in state.entities_of_type(leaper_game.CAR):
                assert int(car.y) in road
            for log in state.entities_of_type(leaper_game.LOG):
                assert int(log.y) in water
            assert state.agent().y < tail.bottom_road_y


def test_leaper_levels_of_one_seed_are_nested(generators):
    """Fig. 10: adding water lanes keeps the road car for car, and vice versa."""
    gen = generators[("Leaper", "easy")]

    def lanes(theta, kind):
        state = decode(gen.make(theta, 5).state)
        base_y = state.tail.bottom_road_y if kind == leaper_game.CAR else state.tail.bottom_water_y
        return sorted((round(e.x, 4), round(e.y - base_y, 4), e.image_theme) for e in state.entities_of_type(kind))

    for road in range(4):
        cars = {tuple(lanes((road, w), leaper_game.CAR)) for w in range(4)}
        assert len(cars) == 1
    for water in range(4):
        logs = {tuple(lanes((r, water), leaper_game.LOG)) for r in range(4)}
        assert len(logs) == 1


def test_maze_predictor_agrees_with_the_state(generators):
    jumper = generators[("Maze", "hard")].jumper
    for seed in range(40):
        theta = maze_game.measure_maze(jumper.vanilla(seed))
        assert maze_game._predict(seed, theta, "hard")
        assert not maze_game._predict(seed, theta + 1, "hard")


@pytest.mark.parametrize("name", ["Maze", "BossFight"])
def test_seed_conditioned_levels_are_procgens_bytes_with_done_set(name):
    """A seed-conditioned level skips decode / validate / encode of the jump's bytes: they must
    be exactly what the validated route gives, and pass the validator."""
    spec = GAME_SPECS[name]
    for mode in ("easy", "hard"):
        gen = LevelGenerator(spec, mode, cache_size=0)
        space = gen.task_space
        rng = np.random.default_rng(5)
        for level_seed in range(12):
            level = gen.make(space.sample(rng), level_seed)
            raw, state = gen.jumper.vanilla_with_bytes(level.procgen_seed)
            assert raw != level.state and decode(raw).header.done == 0
            state.header.done = 1
            assert level.state == validation.checked_state_bytes(state, game=spec.game, distribution_mode=gen.mode_id)
            assert decode(level.state).header.done == 1
        gen.close()


def test_bad_requests_raise_clear_errors(generators):
    gen = generators[("Leaper", "easy")]
    with pytest.raises(ValueError, match="road_lanes"):
        gen.make([4, 0], 0)
    for seed in (-1, 2**64 + 1):  # 2**64 + 1 would name the level of seed 1
        with pytest.raises(ProcgenStateError, match=rf"level_seed must be in \[0, 2\*\*63\), got {seed}"):
            gen.make([0, 0], seed)
    with pytest.raises(ValueError, match="no task space"):
        LEAPER.task_space("extreme")
    with pytest.raises(ValueError, match="exactly one"):
        GameSpec("X", "maze", {"easy": MAZE.task_spaces["easy"]}, 500, measure=maze_game.measure_maze)
    with pytest.raises(ValueError, match="base_seed= is for games realized by state editing"):
        dataclasses.replace(MAZE, base_seed=lambda level_seed, mode: level_seed)


def test_load_state_validates_before_procgen_sees_the_bytes(generators):
    class Recorder:
        calls = 0

        def call_c_func(self, *args):
            Recorder.calls += 1

    level = generators[("Maze", "easy")].make([1], 3)
    bad = decode(level.state)
    bad.entities = []
    with pytest.raises(ProcgenStateError, match="no PLAYER"):
        load_state(Recorder(), 0, bad, game="maze")
    with pytest.raises(ProcgenStateError):
        load_state(Recorder(), 0, level.state[:-8], game="maze")
    with pytest.raises(ProcgenStateError, match="env runs 'leaper'"):
        load_state(Recorder(), 0, level.state, game="leaper")
    assert Recorder.calls == 0
    load_state(Recorder(), 0, level.state, game="maze")
    assert Recorder.calls == 1


class _RecordingEnv:
    """Stands in for a Procgen env's C interface: records what would reach set_state."""

    def __init__(self) -> None:
        self.loaded: list[bytes] = []

    def call_c_func(self, name, index, data, length):
        assert name == "set_state" and length == len(data)
        self.loaded.append(bytes(data))


@pytest.fixture(scope="module")
def level_bytes(generators):
    return [generators[("Leaper", "easy")].make([3, 3], 1).state, generators[("Maze", "hard")].make([5], 2).state]


def test_fuzz_load_state_never_passes_unvalidated_bytes(level_bytes):
    """Random cuts, byte flips and random blobs through load_state: either a ProcgenStateError
    before anything reaches set_state, or bytes that decode and validate."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    @given(data=st.data())
    @settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
    def check(data):
        raw = data.draw(st.sampled_from(level_bytes))
        kind = data.draw(st.sampled_from(["cut", "flip", "blob"]))
        if kind == "cut":
            blob = raw[: data.draw(st.integers(0, len(raw) - 1))]
        elif kind == "flip":
            flipped = bytearray(raw)
            for _ in range(data.draw(st.integers(1, 6))):
                flipped[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
            blob = bytes(flipped)
        else:
            blob = data.draw(st.binary(max_size=2048))
        game = codec.peek_game_name(raw)
        env = _RecordingEnv()
        try:
            load_state(env, 0, blob, game=game)
        except ProcgenStateError:
            assert env.loaded == [], "rejected bytes must never reach set_state"
            return
        (loaded,) = env.loaded
        validation.validate(decode(loaded), game=game)
        if kind == "cut":
            pytest.fail("a truncated state was accepted")

    check()


def _reset_states(game: str, mode: str, count: int, seed: int = 5) -> list[bytes]:
    """States of a plain Procgen env right after natural episode ends (random play)."""
    from procgen import ProcgenGym3Env

    env = ProcgenGym3Env(num=4, env_name=game, distribution_mode=mode, rand_seed=seed, num_threads=0)
    rng = np.random.default_rng(seed)
    states: list[bytes] = []
    for _ in range(5000):
        env.act(rng.integers(0, 15, size=4).astype(np.int32))
        _, _, first = env.observe()
        if first.any():
            raws = env.get_state()
            states += [raws[i] for i in np.flatnonzero(first)]
        if len(states) >= count:
            break
    env.close()
    return states[:count]


_EDITED_GAMES = [(name, mode) for name, spec in GAME_SPECS.items() if spec.intervene is not None for mode in spec.task_spaces
                 if name == "Leaper" or mode == "easy"]  # fmt: skip


def _reset_states_to(game: str, mode: str, procgen_seeds: list[int], seed: int = 5) -> list[bytes]:
    """States right after a natural episode end (random play) whose reset was sent to the given
    Procgen seeds, as the vector env sends its slots' resets (a one-seed range in the state)."""
    from procgen import ProcgenGym3Env

    env = ProcgenGym3Env(num=1, env_name=game, distribution_mode=mode, rand_seed=seed, num_threads=0)
    rng = np.random.default_rng(seed)
    states = []
    for procgen_seed in procgen_seeds:
        data = bytearray(env.get_state()[0])
        offsets = codec.header_offsets(bytes(data))
        struct.pack_into("<ii", data, offsets["level_seed_low"], procgen_seed, procgen_seed + 1)
        env.set_state([bytes(data)])
        env.act(rng.integers(0, 15, size=1).astype(np.int32))
        while not env.observe()[2][0]:
            env.act(rng.integers(0, 15, size=1).astype(np.int32))
        states.append(env.get_state()[0])
    env.close()
    return states


@pytest.mark.parametrize("name, mode", _EDITED_GAMES)
def test_level_from_a_natural_reset_equals_the_jumped_level(name, mode):
    """make_from_reset (no seed jump) gives byte for byte the level make(θ, level seed) gives."""
    spec = GAME_SPECS[name]
    gen = LevelGenerator(spec, mode, cache_size=0)
    rng = np.random.default_rng(0)
    if spec.base_seed is None:  # the level seed is the seed Procgen's reset drew
        resets = [(raw, None) for raw in _reset_states(spec.game, mode, 4)]
    else:  # the reset was sent to the level seed's base
        level_seeds = [3, 77, 2**31 - 2, 123456789]
        resets = list(zip(_reset_states_to(spec.game, mode, [gen.base_seed(s) for s in level_seeds]), level_seeds))
    for raw, level_seed in resets:
        theta = gen.task_space.sample(rng)
        adopted = gen.make_from_reset(raw, theta, level_seed)
        expected_seed = decode(raw).header.current_level_seed if level_seed is None else level_seed
        assert adopted.level_seed == expected_seed
        assert adopted.procgen_seed == decode(raw).header.current_level_seed
        assert adopted.state == gen.make(theta, adopted.level_seed).state, f"{name}/{mode}: {theta.tolist()}"
        assert adopted.measured_task.tolist() == theta.tolist()
    gen.close()


def test_make_from_reset_refuses_what_it_cannot_adopt(generators):
    maze_raw = _reset_states("maze", "easy", 1)[0]
    with pytest.raises(ProcgenStateError, match="seed conditioning"):
        generators[("Maze", "easy")].make_from_reset(maze_raw, [1])
    with pytest.raises(ProcgenStateError, match="expected leaper"):
        generators[("Leaper", "easy")].make_from_reset(maze_raw, [1, 1])
    gen = generators[("Leaper", "easy")]
    gen.jumper.jump(gen.base_seed(3))
    gen.env.act(np.array([4], dtype=np.int32))  # one step into the level
    with pytest.raises(ProcgenStateError, match="steps into its episode"):
        gen.make_from_reset(gen.jumper.read_state(), [1, 1], 3)
    raw = gen.jumper.jump(gen.base_seed(3))
    with pytest.raises(ProcgenStateError, match="pass the level seed"):
        gen.make_from_reset(raw, [1, 1])
    with pytest.raises(ProcgenStateError, match=f"level seed 4 is built on vanilla level {gen.base_seed(4)}"):
        gen.make_from_reset(raw, [1, 1], 4)
    assert gen.make_from_reset(raw, [1, 1], 3).state == gen.make([1, 1], 3).state
