"""ACCEL: edits in bounds, at most n axes changed, fresh level seeds, easy bases across the batch."""

from __future__ import annotations

import doctest
import json

import numpy as np
import pytest

import curriculum_envs.mutations as mutations
import curriculum_envs.teachers.accel as accel_module
from curriculum_envs.bipedal import BIPEDAL_TASK_SPACE, MUTATION_STEPS, mutate
from curriculum_envs.errors import CheckpointError, InvalidTaskError
from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE
from curriculum_envs.mutations import resolve_level_generator, resolve_mutation, step_mutation
from curriculum_envs.spaces import Axis, TaskSpace
from curriculum_envs.teachers import ACCEL, Episode, make_teacher
from curriculum_envs.teachers.accel import ReplayRecord
from curriculum_envs.teachers.plr_weights import choose_easy_bases, easiness

LINE = TaskSpace([Axis("x", 1, 10, kind="int")], solved_threshold=0.7)
INTEGER = TaskSpace([Axis("rooms", 1, 4, kind="int"), Axis("doors", 0, 3, kind="int")], solved_threshold=0.7)
CONTINUOUS = TaskSpace([Axis("size", 0.0, 2.0, step=0.25), Axis("speed", -1.0, 1.0, step=0.5)], solved_threshold=0.7)
MIXED = TaskSpace(
    [Axis("rooms", 1, 6, kind="int", step=2), Axis("size", 0.0, 1.0, step=0.1), Axis("fixed", 3.0, 3.0)],
    solved_threshold=0.7,
)
SPACES = {"integer": INTEGER, "continuous": CONTINUOUS, "mixed": MIXED}


def test_module_doctests():
    for module in (accel_module, mutations):
        failures, tried = doctest.testmod(module)
        assert tried > 0 and failures == 0, module.__name__


# ------------------------------------------------------------------------------ mutations
@pytest.mark.parametrize("kind", sorted(SPACES))
@pytest.mark.parametrize("n_edits", [0, 1, 3, 5])
def test_step_mutation_in_bounds_and_at_most_n_axes(kind, n_edits):
    space = SPACES[kind]
    rng = np.random.default_rng(n_edits)
    steps = space.steps
    for _ in range(300):
        theta = space.sample(rng)
        child = step_mutation(space, theta, rng, n_edits)
        assert space.contains(child)
        changed = child != theta
        assert int(changed.sum()) <= n_edits
        assert not changed[space.high == space.low].any()  # fixed axes never move
        # each edit moves one axis by at most its step (clipping can only shorten a move)
        assert np.all(np.abs(child - theta) <= n_edits * steps + 1e-12)
        if n_edits == 1 and changed.any():
            axis = int(np.flatnonzero(changed)[0])
            at_bound = child[axis] in (space.low[axis], space.high[axis])
            assert at_bound or np.isclose(abs(child[axis] - theta[axis]), steps[axis])


def test_step_mutation_one_edit_is_one_step():
    rng = np.random.default_rng(0)
    children = {float(step_mutation(LINE, [5], rng, 1)[0]) for _ in range(50)}
    assert children == {4.0, 6.0}
    assert {float(step_mutation(LINE, [1], rng, 1)[0]) for _ in range(50)} == {1.0, 2.0}  # clipped at low


def test_bipedal_mutation_uses_accels_edit_sizes_and_a_fresh_seed():
    rng = np.random.default_rng(0)
    space = BIPEDAL_TASK_SPACE
    sizes = np.array([MUTATION_STEPS[name] for name in space.names])
    seeds = set()
    for _ in range(300):
        theta = space.sample(rng)
        child, seed = mutate(theta, rng, 3)
        assert space.contains(child) and int(np.count_nonzero(child != theta)) <= 3
        delta = np.abs(child - theta)
        assert np.all(delta <= 3 * sizes + 1e-9)
        seeds.add(seed)
    assert len(seeds) == 300
    teacher = make_teacher("accel", space)  # the domain declares its operator and easy levels
    assert teacher.accel_config.mutation == "bipedal"
    assert teacher.accel_config.new_levels == "bipedal"
    assert teacher.config.replay_prob == 0.9
    assert make_teacher("robust_plr", space).config.buffer_size == 1000


def test_resolve_mutation_checks_what_the_operator_returns():
    bad, _ = resolve_mutation(LINE, lambda theta, rng, n: theta + 100)
    # out-of-bounds results are clipped into Θ (as every sampler here does), a wrong shape is an error
    assert LINE.contains(bad(np.array([5.0]), np.random.default_rng(0), 1)[0])
    wrong, _ = resolve_mutation(LINE, lambda theta, rng, n: [1.0, 2.0])
    with pytest.raises(InvalidTaskError):
        wrong(np.array([5.0]), np.random.default_rng(0), 1)
    with pytest.raises(ValueError, match="mutation must be one of 'step', 'bipedal'"):
        resolve_mutation(LINE, "no_colon")
    with pytest.raises(ValueError, match="n_edits"):
        step_mutation(LINE, [5], np.random.default_rng(0), -1)
    generate, name = resolve_level_generator(LINE, "easiest")
    assert name == "easiest" and generate(np.random.default_rng(0)).tolist() == [1.0]


# ------------------------------------------------------------------------------ easy bases
def test_easiness_and_choice_of_the_lowest_as_the_reference_code_or_the_highest():
    values = easiness([0.9, 0.95, 0.3, 0.5], [0.1, 3.0, 0.0, -2.0])
    np.testing.assert_allclose(values, [0.8, -0.05, 0.3, 1.5])  # |GAE| clamped to [−1, 1]
    assert choose_easy_bases(values, 2).tolist() == [1, 2]  # DCD: argsort(...)[:4], ascending
    assert choose_easy_bases(values, 2, order="highest").tolist() == [3, 0]
    assert choose_easy_bases([0.1, 0.9, 0.5, 0.9], 2, order="highest").tolist() == [1, 3]
    with pytest.raises(ValueError, match="positive integer"):
        choose_easy_bases(values, 0)
    with pytest.raises(ValueError, match="'top'"):
        choose_easy_bases(values, 1, order="top")


def _warm_accel(seed: int = 0, **kwargs) -> ACCEL:
    options = dict(buffer_size=3, min_fill=1.0, replay_prob=1.0, replay_batch=6, num_bases=1, num_edits=1)
    options.update(kwargs)
    teacher = ACCEL(LINE, seed=seed, **options)
    for task, level_seed in ((2, 20), (5, 50), (8, 80)):  # three levels far apart on the line
        teacher.observe(Episode(np.array([float(task)]), 0.0, 10, level_seed=level_seed))
    return teacher


@pytest.mark.parametrize("bases", ["lowest", "highest"])
def test_bases_are_chosen_across_the_whole_batch(bases):
    """Returns and |GAE| per level: 2 → 0.9 − 0.1 = 0.8, 5 → 0.95 − 1 = −0.05, 8 → 0.3 − 0 = 0.3.

    By default the base is the batch's level of lowest value (θ = 5 when it was replayed), as
    the reference code takes it; with ``bases="highest"`` the highest (θ = 2 when replayed);
    either wherever the level sits in the batch (never simply the first env's level).
    """
    returns, gae = {2.0: 0.9, 5.0: 0.95, 8.0: 0.3}, {2.0: 0.1, 5.0: 3.0, 8.0: 0.0}
    value = {task: returns[task] - min(gae[task], 1.0) for task in returns}
    bases_seen = set()
    for seed in range(8):
        teacher = _warm_accel(seed, bases=bases)
        episode_id, replayed = 0, []
        while teacher.accel.edits == 0:
            task, level_seed = teacher.sample_level()
            assert teacher.is_replay_level(level_seed)
            episode = Episode(task, returns[task[0]], 10, level_seed=level_seed, episode_id=episode_id)
            teacher.observe(episode)
            teacher.observe_score(episode, gae[task[0]])
            replayed.append(float(task[0]))
            episode_id += 1
        assert episode_id == 6
        pick = min if bases == "lowest" else max
        base = pick(set(replayed), key=value.get)
        bases_seen.add(base)
        children = teacher.accel.children
        assert len(children) == 6
        assert all(abs(child[0][0] - base) == 1.0 for child in children)  # one edit of the base
        parent_seeds = {20, 50, 80}
        child_seeds = [child[1] for child in children]
        assert len(set(child_seeds)) == 6 and not parent_seeds & set(child_seeds)
        # children are handed out next, as new levels (not replays: no gradient on them)
        for child_task, child_seed in [list(c) for c in children]:
            task, level_seed = teacher.sample_level()
            assert (task.tolist(), level_seed) == (child_task, child_seed)
            assert not teacher.is_replay_level(level_seed)
    assert (5.0 if bases == "lowest" else 2.0) in bases_seen


def test_base_values_group_by_level_and_fall_back_to_returns():
    teacher = _warm_accel()
    batch = [
        ReplayRecord([2.0], 20, 0, 1.0, None),
        ReplayRecord([2.0], 20, 1, 0.0, None),
        ReplayRecord([8.0], 80, 2, 0.6, 0.4),
    ]
    keys, values = teacher.base_values(batch)
    assert keys == [((2.0,), 20), ((8.0,), 80)]
    # level 2 has no learner score: its return-based score (max 0 − mean 0 = 0, from the buffer) stands in
    np.testing.assert_allclose(values, [0.5 - 0.0, 0.6 - 0.4])


@pytest.mark.parametrize("kind", sorted(SPACES))
def test_every_space_kind(kind):
    space = SPACES[kind]
    teacher = ACCEL(space, seed=2, buffer_size=10, min_fill=0.5, replay_batch=4, num_bases=2)
    made = set()
    for step in range(300):
        task, level_seed = teacher.sample_level()
        assert space.contains(task)
        teacher.observe(Episode(task, float(step % 4) / 3, 5, level_seed=level_seed))
        made.add(tuple(task))
    assert teacher.accel.edits > 5
    assert len(made) > 3  # edits move away from θ_e


def _drive(teacher, steps, start=0):
    out = []
    for step in range(start, start + steps):
        task, level_seed = teacher.sample_level()
        out.append((task.tolist(), level_seed, teacher.is_replay_level(level_seed)))
        episode = Episode(task, float(np.cos(step)) ** 2, 5, level_seed=level_seed, episode_id=step)
        teacher.observe(episode)
        if step % 2:
            teacher.observe_score(episode, float(step % 7) / 7)
    return out


def test_state_dict_json_round_trip_and_determinism():
    kwargs = dict(buffer_size=8, min_fill=0.5, replay_batch=3, num_bases=2)
    teacher = ACCEL(MIXED, seed=4, **kwargs)
    _drive(teacher, 70)
    assert teacher.accel.edits > 0
    state = json.loads(json.dumps(teacher.state_dict()))
    restored = ACCEL(MIXED, seed=0, **kwargs)
    restored.load_state_dict(state)
    assert _drive(restored, 60, 70) == _drive(teacher, 60, 70)
    assert _drive(ACCEL(MIXED, seed=4, **kwargs), 50) == _drive(ACCEL(MIXED, seed=4, **kwargs), 50)
    with pytest.raises(CheckpointError, match="settings"):
        ACCEL(MIXED, seed=0, **{**kwargs, "num_edits": 2}).load_state_dict(state)
    with pytest.raises(CheckpointError, match="settings"):
        ACCEL(MIXED, seed=0, **{**kwargs, "bases": "highest"}).load_state_dict(state)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"edit_prob": 1.5}, "edit_prob"),
        ({"num_edits": -1}, "num_edits"),
        ({"num_bases": 0}, "num_bases"),
        ({"replay_batch": 0}, "replay_batch"),
        ({"bases": "easy"}, "bases must be one of"),
        ({"mutation": "curriculum_envs.nothing:here"}, "never import code"),
        ({"new_levels": 3}, "new_levels"),
        ({"temperature": -1}, "temperature"),
    ],
)
def test_bad_hyperparameters(kwargs, message):
    with pytest.raises(Exception, match=message):
        ACCEL(LINE, **kwargs)


def test_multiroom_defaults():
    teacher = make_teacher("accel", MULTIROOM_TASK_SPACE)
    assert (teacher.config.replay_prob, teacher.accel_config.edit_prob, teacher.accel_config.num_edits) == (0.8, 1.0, 3)
    assert teacher.accel_config.new_levels == "easiest" and teacher.sample_level()[0].tolist() == [1.0]


def test_children_keep_their_own_seeds_when_the_env_offers_one():
    """An offered fresh seed only names a brand-new level: ACCEL's children were given their
    seeds when they were made, and keep them."""
    space = TaskSpace([Axis("x", 0, 5, kind="int")], solved_threshold=1.0)
    accel = ACCEL(
        space, seed=0, replay_batch=2, edit_prob=1.0, num_bases=1, buffer_size=4, min_fill=0.5, replay_prob=1.0
    )
    for k in range(2):
        task, seed = accel.sample_level()
        accel.observe(Episode(task, 0.0, 10, seed, k))
    for k in range(2, 4):  # replays: the batch of two triggers an edit
        task, seed = accel.sample_level()
        accel.observe(Episode(task, 0.0, 10, seed, k))
    assert len(accel.accel.children) == 2
    expected = [int(child[1]) for child in accel.accel.children]
    handed = []
    for _ in range(2):
        accel.offer_fresh_seed(424242)
        handed.append(accel.sample_level()[1])
    assert handed == expected and 424242 not in handed
    accel.offer_fresh_seed(424242)
    _, seed = accel.sample_level()  # replay_prob 1 and a warm buffer: a replay keeps its seed
    assert accel.is_replay_level(seed) and seed != 424242


def test_an_operator_for_another_space_is_refused_when_the_teacher_is_made():
    """BipedalWalker's operator on a 2-D space is refused when the teacher is made, naming the
    operator, not at ACCEL's first edit hours into a run."""
    small = TaskSpace([Axis("a", 0, 4, kind="int"), Axis("x", 0.0, 1.0)], solved_threshold=1.0)
    with pytest.raises(ValueError, match=r"accel: mutation bipedal does not work on this task space"):
        ACCEL(small, mutation="bipedal")
    with pytest.raises(ValueError, match=r"accel: new_levels bipedal does not work"):
        ACCEL(small, new_levels="bipedal")
    # a misspelt built-in name lists the names there are
    with pytest.raises(
        ValueError, match=r"new_levels must be one of 'easiest', 'uniform', 'bipedal' or a Python callable"
    ):
        ACCEL(small, new_levels="uniforms")
    with pytest.raises(ValueError, match=r"mutation must be one of 'step', 'bipedal' or a Python callable"):
        ACCEL(small, mutation="steps")


@pytest.mark.parametrize("path", ["evilmod:mutate", "sys:exit", "builtins:input", "os:system"])
def test_data_never_names_code_for_accel_to_run(tmp_path, monkeypatch, path):
    """A task space or config naming 'module:function' is refused; nothing is imported or called."""
    import json
    import sys

    from curriculum_envs.teachers import make_teacher

    (tmp_path / "evilmod.py").write_text(
        "import pathlib\npathlib.Path('ran').write_text('yes')\ndef mutate(theta, rng, n):\n    return theta\n"
    )
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    data = LINE.to_dict()
    data["teacher_defaults"] = {"accel": {"mutation": path}}
    space = TaskSpace.from_dict(json.loads(json.dumps(data)))
    with pytest.raises(
        ValueError, match=f"mutation '{path}' looks like an import path: task spaces and config files never import code"
    ):
        make_teacher("accel", space)
    with pytest.raises(ValueError, match="looks like an import path"):
        ACCEL(LINE, new_levels=path)
    assert "evilmod" not in sys.modules and not (tmp_path / "ran").exists()


def test_user_operators_are_callables_or_registered_in_code(monkeypatch):
    import pickle

    monkeypatch.setattr(mutations, "_MUTATIONS", dict(mutations._MUTATIONS))  # the registration is undone

    def halve(theta, rng, n_edits):
        return theta / 2

    teacher = ACCEL(LINE, mutation=halve, seed=0)
    assert teacher.accel_config.mutation.endswith("halve")
    mutations.register_mutation("halve-for-test", halve)
    data = LINE.to_dict()
    data["teacher_defaults"] = {"accel": {"mutation": "halve-for-test"}}
    from curriculum_envs.teachers import make_teacher

    assert make_teacher("accel", TaskSpace.from_dict(data)).accel_config.mutation == "halve-for-test"
    with pytest.raises(ValueError, match="built in"):
        mutations.register_mutation("step", halve)
    with pytest.raises(ValueError, match="without ':'"):
        mutations.register_mutation("a:b", halve)
    pickle.loads(pickle.dumps(ACCEL(LINE, seed=0)))  # the built-in operators pickle (a lambda did not)


@pytest.mark.parametrize("env_id", ["CurriculumMultiRoom-v0", "CurriculumBipedalWalker-v0"])
def test_an_env_holding_an_accel_teacher_pickles_and_goes_on_where_it_was(env_id):
    """Both domains' operators (step edits, BipedalWalker's mutate and easy region) pickle, so an
    env with its ACCEL teacher can be sent to a worker or saved whole; the copy draws what the
    original draws."""
    import pickle

    import gymnasium as gym

    import curriculum_envs  # noqa: F401  (the ids)

    env = gym.make(env_id, teacher="accel", teacher_kwargs={"replay_prob": 0.5})
    _, info = env.reset(seed=0)
    teacher = env.get_wrapper_attr("teacher")
    for k in range(6):  # a buffer with levels in it
        teacher.observe(Episode(info["task"], 0.1 * k, 10, level_seed=k))
        teacher.sample()
    copy = pickle.loads(pickle.dumps(env))
    restored = copy.get_wrapper_attr("teacher")
    assert restored is not teacher and restored.state_dict() == teacher.state_dict()
    for _ in range(4):
        np.testing.assert_array_equal(copy.reset()[1]["task"], env.reset()[1]["task"])
    env.close()
    copy.close()
