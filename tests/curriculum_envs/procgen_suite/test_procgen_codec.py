"""Procgen state codec and validator: byte-exact round trip for all 16 games, validation, and a fuzz test.

The fuzz tests never hand a state to Procgen in this process: they only decode / validate /
encode. Every mutated state the validator *accepts* is collected, and the last test loads all of
them into Procgen in a subprocess (``load_state``, then random steps); the process must survive.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

pytest.importorskip("procgen")

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from curriculum_envs.procgen_suite import codec, validation  # noqa: E402
from curriculum_envs.procgen_suite.codec import ProcgenStateError, decode, encode  # noqa: E402
from curriculum_envs.procgen_suite.validation import validate  # noqa: E402

FUZZ = settings(max_examples=120, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))


def _play_states(game: str, mode: str, steps: int = 48, every: int = 16, num: int = 2, seed: int = 0) -> list[bytes]:
    from procgen import ProcgenGym3Env

    env = ProcgenGym3Env(num=num, env_name=game, distribution_mode=mode, rand_seed=seed, num_threads=0)
    rng = np.random.default_rng(seed)
    states = list(env.get_state())
    for step in range(1, steps + 1):
        env.act(rng.integers(0, 15, size=num).astype(np.int32))
        if step % every == 0:
            states += env.get_state()
    env.close()
    return states


@pytest.fixture(scope="module")
def states() -> dict[tuple[str, str], list[bytes]]:
    """States of random play for every game in easy and hard mode (8 per game and mode)."""
    return {(game, mode): _play_states(game, mode) for game in codec.GAMES for mode in ("easy", "hard")}


ACCEPTED: list[tuple[str, int, bytes]] = []  # mutated states the validator let through


def test_round_trip_is_byte_exact_for_all_games(states):
    for (game, mode), raws in states.items():
        for raw in raws:
            state = decode(raw)
            assert state.game == game
            assert isinstance(state.tail, codec.TAIL_TYPES[game])
            assert encode(state) == raw, f"{game}/{mode}: round trip changed the bytes"
            validate(state, game=game, distribution_mode={"easy": 0, "hard": 1}[mode])


def test_typed_structures(states):
    leaper = decode(states[("leaper", "easy")][0])
    assert leaper.header.version == 0 and leaper.header.distribution_mode == 0
    assert isinstance(leaper.entities[0], codec.Entity)
    assert leaper.agent().type == codec.PLAYER
    assert leaper.grid.as_array().shape == (leaper.base.main_height, leaper.base.main_width)
    assert isinstance(leaper.tail.road_lane_speeds, list)
    star = decode(states[("starpilot", "hard")][-1])
    assert all(isinstance(e, codec.Entity) for e in star.tail.spawners)
    assert codec.peek_game_name(states[("heist", "easy")][0]) == "heist"


def _edited(raw: bytes, edit) -> codec.ProcgenState:
    state = decode(raw)
    edit(state)
    return state


@pytest.mark.parametrize(
    "game, edit, message",
    [
        ("maze", lambda s: setattr(s, "entities", [e for e in s.entities if e.type != 0]), "no PLAYER"),
        ("bossfight", lambda s: setattr(s, "entities", [e for e in s.entities if e.type != 2]), "no BOSS"),
        ("bossfight", lambda s: setattr(s, "entities", [e for e in s.entities if e.type != 3]), "no SHIELDS"),
        ("jumper", lambda s: setattr(s, "entities", [e for e in s.entities if e.type != 1]), "no GOAL"),
        ("leaper", lambda s: setattr(s.entities[0], "image_theme", 5), "image_theme"),
        ("maze", lambda s: setattr(s.entities[0], "image_theme", -1), "image_theme"),
        ("coinrun", lambda s: setattr(s.tail, "wall_theme", 6), "wall_theme"),
        ("maze", lambda s: setattr(s.base, "background_index", 9), "background_index"),
        ("maze", lambda s: setattr(s.grid, "data", s.grid.data[:-1]), "grid holds"),
        ("maze", lambda s: s.grid.set(0, 0, 1000), "object id 1000"),
        ("maze", lambda s: setattr(s.header, "distribution_mode", 2), "not supported by maze"),
        ("maze", lambda s: setattr(s.header, "use_generated_assets", 1), "use_generated_assets"),
        ("maze", lambda s: setattr(s.header, "game_name", "pong"), "not a Procgen game"),
        ("maze", lambda s: setattr(s.header.rand_gen, "state", "1 2 3"), "mt19937"),
        ("maze", lambda s: setattr(s.header, "level_seed_high", s.header.level_seed_low), "level_seed_high"),
        ("leaper", lambda s: setattr(s.entities[0], "x", float("nan")), r"entities\[0\]\.x"),
        ("leaper", lambda s: setattr(s.entities[0], "vx", 1e6), r"entities\[0\]\.vx"),
        ("heist", lambda s: setattr(s.tail, "has_keys", []), "has_keys"),
        ("chaser", lambda s: setattr(s.tail, "free_cells", [10**6]), "free_cells"),
        ("bossfight", lambda s: setattr(s.tail, "attack_modes", []), "attack_modes"),
        ("leaper", lambda s: setattr(s.tail, "goal_y", 99), "lanes do not fit"),
        ("maze", lambda s: setattr(s.tail, "maze_dim", 4), "maze_dim"),
        ("maze", lambda s: setattr(s.base, "visibility", 0.0), "visibility"),
    ],
)
def test_validator_rejects_states_that_kill_procgen(states, game, edit, message):
    raws = states[(game, "easy")] + states[(game, "hard")]
    raw = next(r for r in raws if game != "heist" or any(e.type in (1, 2) for e in decode(r).entities))
    with pytest.raises(ProcgenStateError, match=message):
        validate(_edited(raw, edit))


def test_validated_generator_texts_are_remembered_but_every_other_check_still_runs(states):
    """A std::mt19937 text that passed is not parsed again (most states share two of their three
    generators); a generator that is not seeded, or any other text, is still refused."""
    state = decode(states[("maze", "easy")][0])
    validate(state)
    assert state.header.rand_gen.state in validation._VALID_MT_TEXTS
    validate(state)  # the remembered text passes again
    unseeded = _edited(states[("maze", "easy")][0], lambda s: setattr(s.header.rand_gen, "is_seeded", 0))
    with pytest.raises(ProcgenStateError, match="is_seeded"):
        validate(unseeded)
    text = state.header.rand_gen.state
    for broken in (text[:-1] + "9999", text.replace(" ", "  ", 1), text + " 1"):
        bad = _edited(states[("maze", "easy")][0], lambda s: setattr(s.header.rand_gen, "state", broken))
        with pytest.raises(ProcgenStateError, match="mt19937"):
            validate(bad)
        assert broken not in validation._VALID_MT_TEXTS


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda s: setattr(s.entities[0], "vx", 1e6), r"entities\[0\]\.vx"),
        (lambda s: setattr(s.entities[0], "image_theme", 5), "image_theme"),
        (
            lambda s: setattr((getattr(s.tail, "spawners", None) or s.entities)[0], "x", float("nan")),
            r"(spawners|entities)\[0\]\.x",
        ),
    ],
)
def test_checked_bytes_range_check_the_entities_encode_packed(states, edit, message):
    """checked_state_bytes checks the entity bytes its strict encode packed (not packed twice):
    a value that packs fine but is out of range is still refused, in entities and spawners."""
    for game in ("leaper", "starpilot"):
        state = _edited(states[(game, "hard")][-1], edit)
        with pytest.raises(ProcgenStateError, match=message):
            validation.checked_state_bytes(state, game=game)


def test_validator_checks_expected_game_and_mode(states):
    state = decode(states[("maze", "easy")][0])
    with pytest.raises(ProcgenStateError, match="the env runs 'leaper'"):
        validate(state, game="leaper")
    with pytest.raises(ProcgenStateError, match="distribution_mode = 0"):
        validate(state, distribution_mode=1)
    star = decode(states[("starpilot", "easy")][0])
    if len(star.tail.spawners) > 1:
        star.tail.spawners.reverse()
        with pytest.raises(ProcgenStateError, match="sorted by spawn_time"):
            validate(star)


def test_structural_errors_name_the_field(states):
    raw = states[("leaper", "easy")][0]
    with pytest.raises(ProcgenStateError, match="end marker"):
        decode(raw[:-4] + b"\0\0\0\0")
    with pytest.raises(ProcgenStateError, match="trailing bytes"):
        decode(raw + b"\0")
    with pytest.raises(ProcgenStateError, match="truncated"):
        decode(raw[:100])
    state = decode(raw)
    state.entities[0].type = 2**40
    with pytest.raises(ProcgenStateError):
        validation.checked_state_bytes(state)
    assert issubclass(ProcgenStateError, ValueError)


# ------------------------------------------------------------------------------ fuzzing
_POOL_KEYS = [(g, "easy") for g in codec.GAMES] + [
    (g, "hard") for g in ("leaper", "maze", "bossfight", "heist", "starpilot")
]
_INTS = st.one_of(
    st.sampled_from(
        [-(2**31), -100, -2, -1, 0, 1, 2, 3, 4, 5, 9, 10, 11, 50, 51, 99, 100, 101, 624, 625, 1002, 2**31 - 1]
    ),
    st.integers(-(2**31), 2**31 - 1),
)
_FLOATS = st.one_of(
    st.sampled_from([0.0, -0.0, 1.0, -1.0, 0.5, 1e-6, 1e6, 3e38, float("nan"), float("inf"), -float("inf")]),
    st.floats(width=32, allow_nan=True, allow_infinity=True),
)
_LAYOUTS = {"header": codec.HEADER_LAYOUT, "base": codec.BASE_LAYOUT}


def _record_if_accepted(state: codec.ProcgenState, mode: str) -> None:
    try:
        data = validation.checked_state_bytes(state, game=state.game)
    except ProcgenStateError:
        return
    if len(ACCEPTED) < 400:
        ACCEPTED.append((state.game, mode, data))


@given(data=st.data())
@FUZZ
def test_fuzz_random_field_edits_are_rejected_or_safe(states, data):
    game, mode = data.draw(st.sampled_from(_POOL_KEYS))
    raws = states[(game, mode)]
    state = decode(data.draw(st.sampled_from(raws)))
    for _ in range(data.draw(st.integers(1, 3))):
        target = data.draw(st.sampled_from(["header", "base", "tail", "entity", "entities", "grid"]))
        if target in ("header", "base", "tail"):
            layout = _LAYOUTS.get(target, codec.TAIL_LAYOUTS[game])
            fields = [(n, k) for n, k in layout if not n.startswith("@") and k in ("i", "f", "b", "vi", "vf", "vb")]
            if not fields:
                continue
            name, kind = data.draw(st.sampled_from(fields))
            obj = getattr(state, target)
            if kind in ("i", "b"):
                value = data.draw(_INTS)
            elif kind == "f":
                value = data.draw(_FLOATS)
            else:
                item = _FLOATS if kind == "vf" else _INTS
                value = data.draw(st.lists(item, max_size=8))
            setattr(obj, name, value)
        elif target == "entity" and state.entities:
            entity = data.draw(st.sampled_from(state.entities))
            name, kind = data.draw(st.sampled_from(codec.ENTITY_FIELDS))
            setattr(entity, name, data.draw(_INTS if kind == "i" else _FLOATS))
        elif target == "entities":
            op = data.draw(st.sampled_from(["drop", "duplicate", "clear"]))
            if op == "clear":
                state.entities = []
            elif state.entities:
                i = data.draw(st.integers(0, len(state.entities) - 1))
                if op == "drop":
                    del state.entities[i]
                else:
                    state.entities.append(state.entities[i].copy())
        elif target == "grid":
            i = data.draw(st.integers(0, state.grid.data.size - 1))
            state.grid.data[i] = np.int32(data.draw(st.integers(-(2**31), 2**31 - 1)))
    _record_if_accepted(state, mode)


@given(data=st.data())
@FUZZ
def test_fuzz_truncated_and_flipped_bytes(states, data):
    game, mode = data.draw(st.sampled_from(_POOL_KEYS))
    raw = data.draw(st.sampled_from(states[(game, mode)]))
    cut = data.draw(st.integers(0, len(raw) - 1))
    with pytest.raises(ProcgenStateError):
        decode(raw[:cut])
    flipped = bytearray(raw)
    for _ in range(data.draw(st.integers(1, 4))):
        flipped[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
    try:
        state = decode(bytes(flipped))
    except ProcgenStateError:
        return
    _record_if_accepted(state, mode)


@given(st.binary(max_size=4096))
@FUZZ
def test_fuzz_random_bytes_never_decode(blob):
    with pytest.raises(ProcgenStateError):
        validate(decode(blob))


def test_accepted_mutations_do_not_kill_procgen(tmp_path):
    """Every mutated state the validator accepted, loaded and stepped in a subprocess."""
    assert ACCEPTED, "the fuzz tests above should have produced accepted (harmless) edits"
    path = tmp_path / "accepted.json"
    path.write_text(json.dumps([(g, m, d.hex()) for g, m, d in ACCEPTED]))
    script = textwrap.dedent(
        f"""
        import json, numpy as np
        from procgen import ProcgenGym3Env
        from curriculum_envs.procgen_suite.levels import load_state
        envs = {{}}
        rng = np.random.default_rng(0)
        for game, mode, hexdata in json.load(open({str(path)!r})):
            key = (game, mode)
            if key not in envs:
                envs[key] = ProcgenGym3Env(num=1, env_name=game, distribution_mode=mode, num_threads=0)
            env = envs[key]
            load_state(env, 0, bytes.fromhex(hexdata), game=game)
            for _ in range(12):
                env.act(rng.integers(0, 15, size=1).astype(np.int32))
                env.observe()
            env.get_state()
        print("survived", len(json.load(open({str(path)!r}))))
        """
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, (
        f"Procgen died on an accepted state (rc {result.returncode}):\n{result.stderr[-3000:]}"
    )
    assert "survived" in result.stdout
    print(result.stdout.strip())


def test_dataclasses_are_typed():
    names = [f.name for f in dataclasses.fields(codec.TAIL_TYPES["leaper"])]
    assert names == ["bottom_road_y", "road_lane_speeds", "bottom_water_y", "water_lane_speeds", "goal_y"]
    assert len(dataclasses.fields(codec.Entity)) == 31


# FruitBot splits each wall row at a uniform point, so a wall segment can be any width down to 0:
# these levels hold segments narrower than 0.001 (easy seed 298: rx ≈ 0.00013; hard 301: 0.00036).
_FRUITBOT_SLIVER_SEEDS = {"easy": 298, "hard": 301}


@pytest.mark.parametrize("mode", ["easy", "hard"])
def test_every_vanilla_level_is_valid(mode):
    """A level Procgen generates is valid by definition: the first state of 40 level seeds of all
    16 games passes (``benchmarks/procgen_vanilla_validity.py`` checks thousands), FruitBot's
    wall slivers included."""
    from curriculum_envs.procgen_suite.levels import DISTRIBUTION_MODES, SeedJumper

    for game in codec.GAMES:
        jumper = SeedJumper(game, mode)
        seeds = [*range(40), *([_FRUITBOT_SLIVER_SEEDS[mode]] if game == "fruitbot" else [])]
        for seed in seeds:
            state = decode(jumper.jump(seed))
            validate(state, game=game, distribution_mode=DISTRIBUTION_MODES[mode])
        jumper.close()
        if game == "fruitbot":  # the last seed is the sliver level
            assert min(e.rx for e in state.entities if e.type == 1) < 1e-3


def test_tiled_slivers_across_the_tiling_are_refused(states):
    """What stalls Procgen is the tile count, not a small radius: FruitBot draws a wall as
    width / height tiles, so a wall 1e-5 high (0.6 s a frame) is refused, one 1e-5 wide is not."""
    raw = states[("fruitbot", "easy")][0]
    validate(_edited(raw, lambda s: setattr(next(e for e in s.entities if e.type == 1), "rx", 1e-5)))
    flat = _edited(raw, lambda s: setattr(next(e for e in s.entities if e.type == 1), "ry", 1e-5))
    with pytest.raises(ProcgenStateError, match=r"entities\[\d+\]: rx = .*tiles"):
        validate(flat)
    with pytest.raises(ProcgenStateError, match="tiles"):
        validation.checked_state_bytes(flat, game="fruitbot")
    empty = _edited(raw, lambda s: [setattr(e, name, 0.0) for e in s.entities if e.type == 1 for name in ("rx", "ry")])
    with pytest.raises(ProcgenStateError, match="tiles"):
        validate(empty)  # 0 / 0 tiles: undefined in Procgen's int conversion
    lava = decode(states[("dodgeball", "easy")][0])
    wall = next(e for e in lava.entities if e.type == 1)
    wall.rx, wall.ry = 1e-5, 2.0  # tiled along its longer side: 200 000 tiles
    with pytest.raises(ProcgenStateError, match="tiles"):
        validate(lava)
    with pytest.raises(ProcgenStateError, match="bg_tile_ratio"):
        validate(_edited(raw, lambda s: setattr(s.base, "bg_tile_ratio", -1e-6)))
    with pytest.raises(ProcgenStateError, match=r"\.rx = -0\.5"):
        validate(_edited(raw, lambda s: setattr(s.entities[0], "rx", -0.5)))
