"""What every registered teacher does alike: which episodes it learns from, which states it loads.

Parametrized over ``teacher_names()`` (aliases included), so a new teacher is covered when it
registers. The checks live in the base class (``Teacher.check_episode`` runs before any
``observe``; ``Teacher.check_state_origin`` runs before any ``load_state_dict`` reads its entries).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from curriculum_envs.errors import CheckpointError, InvalidTaskError
from curriculum_envs.spaces import Axis, TaskSpace
from curriculum_envs.teachers import ACCEL, Episode, Teacher, make_teacher, teacher_names

ROOMS = TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7, name="rooms")
"""The audit's space: MultiRoom's one integer axis."""

MIXED = TaskSpace(
    [Axis("rooms", 1, 4, kind="int"), Axis("gap", 0.1, 0.3, step=0.05)], solved_threshold=0.7, name="mixed"
)
"""An integer and a continuous axis whose high bound (0.3) float32 cannot represent exactly."""

NAMES = teacher_names()
CANONICAL = sorted({make_teacher(name, ROOMS).name for name in NAMES})


def _fed(name: str, space: TaskSpace, episodes: int = 12, seed: int = 0) -> Teacher:
    """A teacher that has learnt from a few episodes of its own tasks (so it has state to lose)."""
    teacher = make_teacher(name, space, seed=seed)
    for k in range(episodes):
        task, level_seed = teacher.sample_level()
        teacher.observe(Episode(task, float(k % 3) / 2, 10 + k, level_seed=level_seed, episode_id=k))
    return teacher


def _snapshot(teacher: Teacher) -> str:
    return json.dumps(teacher.state_dict(), sort_keys=True)


BAD_EPISODES = {
    "out of range": (
        Episode(np.array([9.0]), 0.5, 40),
        InvalidTaskError,
        r"'rooms' got 9, outside its bounds \[1, 4\]",
    ),
    "below range": (Episode(np.array([0.0]), 0.5, 40), InvalidTaskError, r"'rooms' got 0, outside"),
    "wrong length": (Episode(np.array([2.0, 3.0]), 0.5, 40), InvalidTaskError, r"shape \(2,\); expected 1 values"),
    "empty task": (Episode(np.zeros(0), 0.5, 40), InvalidTaskError, r"expected 1 values"),
    "NaN task": (Episode(np.array([np.nan]), 0.5, 40), InvalidTaskError, r"got nan; expected a finite number"),
    "inf task": (Episode(np.array([np.inf]), 0.5, 40), InvalidTaskError, r"got inf; expected a finite number"),
    "fractional rooms": (Episode(np.array([2.5]), 0.5, 40), InvalidTaskError, r"integer axis and got 2\.5"),
    "text task": (Episode("two", 0.5, 40), InvalidTaskError, r"'two'"),
    "negative length": (Episode(np.array([2.0]), 0.5, -3), ValueError, r"length must be .* ≥ 0, got -3"),
    "fractional length": (Episode(np.array([2.0]), 0.5, 2.5), ValueError, r"length .* got 2\.5"),
    "NaN return": (Episode(np.array([2.0]), float("nan"), 40), ValueError, r"return must be a finite number, got nan"),
    "inf return": (Episode(np.array([2.0]), float("inf"), 40), ValueError, r"return must be a finite number, got inf"),
    "-inf return": (Episode(np.array([2.0]), -np.inf, 40), ValueError, r"finite number, got -inf"),
    "text return": (Episode(np.array([2.0]), "high", 40), ValueError, r"finite number, got 'high'"),
}


@pytest.mark.parametrize("case", list(BAD_EPISODES))
@pytest.mark.parametrize("name", NAMES)
def test_every_teacher_refuses_a_bad_episode_alike_and_changes_nothing(name, case):
    episode, error, message = BAD_EPISODES[case]
    teacher = _fed(name, ROOMS)
    before = _snapshot(teacher)
    with pytest.raises(error, match=f"^{teacher.name}.observe: .*{message}"):
        teacher.observe(episode)
    assert _snapshot(teacher) == before


@pytest.mark.parametrize("name", NAMES)
def test_legitimate_episodes_pass_and_are_counted(name):
    """Integer tasks as ints or floats, float32 tasks (0.3 rounds up in float32), lists, numpy
    returns and lengths: what wrappers and users pass."""
    teacher = _fed(name, MIXED)
    episodes, frames = teacher.episodes_observed, teacher.frames_observed
    legitimate = [
        Episode(np.array([4, 0], dtype=np.int64) + np.array([0, 0.3]), 1.0, 5),
        Episode(np.array([4.0, 0.3], dtype=np.float32), np.float32(0.5), np.int64(7)),
        Episode(np.array([1.0, 0.1], dtype=np.float32), np.float64(0.25), 3.0),
        Episode([2, 0.2], 0, 1, level_seed=5, episode_id=99),
    ]
    for episode in legitimate:
        teacher.observe(episode)
    assert teacher.episodes_observed == episodes + 4
    assert teacher.frames_observed == frames + 16
    for _ in range(5):  # and it keeps working on its own tasks afterwards
        task, level_seed = teacher.sample_level()
        assert MIXED.contains(task)
        teacher.observe(Episode(task, 0.5, 10, level_seed=level_seed))


def test_check_episode_returns_clean_episodes_themselves_and_snaps_float32_rounding():
    teacher = make_teacher("dr", MIXED)
    clean = Episode(np.array([2.0, 0.2]), 0.5, 10, level_seed=3, episode_id=1)
    assert teacher.check_episode(clean) is clean
    checked = teacher.check_episode(Episode(np.array([4, 0.3], dtype=np.float32), np.float32(0.5), np.int64(7), 3, 1))
    assert checked.task.dtype == np.float64 and checked.task.tolist() == [4.0, 0.3]  # onto the bound, exactly
    assert (type(checked.episode_return), type(checked.length)) == (float, int)
    assert (checked.level_seed, checked.episode_id) == (3, 1)
    with pytest.raises(InvalidTaskError, match=r"'gap' got 0.3001, outside its bounds \[0.1, 0.3\]"):
        teacher.check_episode(Episode(np.array([4.0, 0.3001]), 0.5, 7))  # past float32 rounding


def test_the_check_runs_once_per_episode_through_subclass_chains():
    """ACCEL → Robust PLR → Teacher: three ``observe`` methods, one check."""

    class CountingACCEL(ACCEL):
        checks = 0

        def check_episode(self, episode):
            type(self).checks += 1
            return super().check_episode(episode)

    teacher = CountingACCEL(ROOMS, seed=0)
    for k in range(5):
        task, level_seed = teacher.sample_level()
        teacher.observe(Episode(task, 0.5, 10, level_seed=level_seed, episode_id=k))
    assert CountingACCEL.checks == 5 and teacher.episodes_observed == 5


def test_a_new_teachers_observe_is_checked_too():
    """The check does not rely on subclasses remembering it: their observe never sees a bad episode."""

    class Recording(Teacher):
        name = "recording"

        def __init__(self, space, seed=None):
            super().__init__(space, seed=seed)
            self.seen = []

        def sample(self):
            return self.space.sample(self.rng)

        def observe(self, episode):
            self.seen.append(episode.task.tolist())  # before super(): the check has already run
            super().observe(episode)

    teacher = Recording(ROOMS)
    with pytest.raises(InvalidTaskError, match=r"^recording.observe: .*'rooms' got 9"):
        teacher.observe(Episode(np.array([9.0]), 0.5, 40))
    teacher.observe(Episode(np.array([3], dtype=np.int32), 0.5, 40))
    assert teacher.seen == [[3.0]] and teacher.episodes_observed == 1


@pytest.mark.parametrize("saver, loader", [(a, b) for a in CANONICAL for b in CANONICAL if a != b])
def test_another_teachers_state_is_refused_by_name(saver, loader):
    state = json.loads(json.dumps(_fed(saver, ROOMS, seed=1).state_dict()))
    teacher = _fed(loader, ROOMS)
    before = _snapshot(teacher)
    with pytest.raises(CheckpointError, match=f"^state is for teacher '{saver}', not '{loader}'$"):
        teacher.load_state_dict(state)
    assert _snapshot(teacher) == before


OTHER_SPACES = {
    "wider bounds": TaskSpace([Axis("rooms", 1, 6, kind="int")], solved_threshold=0.7, name="rooms"),
    "two axes": TaskSpace(
        [Axis("rooms", 1, 4, kind="int"), Axis("size", 0.0, 1.0)], solved_threshold=0.7, name="rooms"
    ),
    "other threshold": TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.5, name="rooms"),
}


@pytest.mark.parametrize("other", list(OTHER_SPACES))
@pytest.mark.parametrize("name", CANONICAL)
def test_a_state_of_another_space_is_refused_before_its_entries_are_read(name, other):
    state = json.loads(json.dumps(_fed(name, OTHER_SPACES[other], seed=1).state_dict()))
    teacher = _fed(name, ROOMS)
    before = _snapshot(teacher)
    with pytest.raises(CheckpointError, match=f"^{name}: state was saved for a different task space"):
        teacher.load_state_dict(state)
    assert _snapshot(teacher) == before


def test_the_space_message_says_what_differs():
    state = _fed("dr", OTHER_SPACES["wider bounds"]).state_dict()
    with pytest.raises(
        CheckpointError,
        match=r"saved axes \['rooms int \[1, 6\] step 1'\], this teacher's \['rooms int \[1, 4\] step 1'\]",
    ):
        make_teacher("dr", ROOMS).load_state_dict(state)
    coarse, fine = TaskSpace([Axis("size", 0.0, 1.0, step=1.0)]), TaskSpace([Axis("size", 0.0, 1.0)])
    with pytest.raises(
        CheckpointError,
        match=r"saved axes \['size float \[0.0, 1.0\] step 1.0'\], this teacher's \['size float \[0.0, 1.0\] step 0.1'\]",
    ):
        make_teacher("dr", fine).load_state_dict(make_teacher("dr", coarse).state_dict())  # differ in step only
    state = _fed("dr", OTHER_SPACES["other threshold"]).state_dict()
    with pytest.raises(CheckpointError, match=r"saved solved_threshold 0.5, this teacher's 0.7"):
        make_teacher("dr", ROOMS).load_state_dict(state)
    # equal bounds and kinds (two Procgen games' axes can be): the name and descriptions say it
    mazes = TaskSpace([Axis("size", 0, 3, kind="int", description="maze cells")], name="Mazes")
    caves = TaskSpace([Axis("size", 0, 3, kind="int", description="cave width")], name="Caves")
    with pytest.raises(
        CheckpointError,
        match=r"\(saved name 'Mazes', this teacher's 'Caves'; saved axis descriptions \['maze cells'\], this teacher's \['cave width'\]\)$",
    ):
        make_teacher("dr", caves).load_state_dict(make_teacher("dr", mazes).state_dict())


def test_a_ready_teacher_of_another_space_is_refused_where_it_is_embedded():
    """Without the check a curriculum that starts easy fails only when it first reaches a task
    outside the env's bounds, possibly hours into a run."""
    from curriculum_envs.curriculum import CurriculumVectorEnv
    from tests.toy_envs import TaskEchoEnv

    hard = make_teacher("ic", OTHER_SPACES["wider bounds"], seed=0)
    with pytest.raises(
        ValueError,
        match=r"the teacher's axes \['rooms int \[1, 6\] step 1'\], the env's \['rooms int \[1, 4\] step 1'\].*make_teacher\('incremental', env.task_space\)",
    ):
        make_teacher(hard, ROOMS)
    with pytest.raises(ValueError, match="another task space"):
        CurriculumVectorEnv([lambda: TaskEchoEnv()] * 2, teacher=hard)
    with pytest.raises(TypeError, match="make_teacher needs the TaskSpace the teacher chooses tasks in.*got NoneType"):
        make_teacher("dr", None)
    # the same axes and target, other name or threshold: its tasks are the env's, so it is taken
    same_axes = make_teacher("dr", OTHER_SPACES["other threshold"], seed=0)
    assert make_teacher(same_axes, ROOMS) is same_axes


@pytest.mark.parametrize("name", CANONICAL)
@pytest.mark.parametrize(
    "state, message",
    [
        ([1, 2], r"teacher state must be a mapping, got list"),
        ({"space": {}}, r"teacher state has no 'teacher' entry"),
    ],
)
def test_a_state_that_is_no_teacher_state_says_so(name, state, message):
    teacher = _fed(name, ROOMS)
    before = _snapshot(teacher)
    with pytest.raises(CheckpointError, match=f"^{name}: {message}"):
        teacher.load_state_dict(state)
    assert _snapshot(teacher) == before


@pytest.mark.parametrize("name", ["robust_plr", "accel"])
def test_replay_teachers_name_themselves_in_entry_errors(name):
    """ACCEL shares Robust PLR's state parsers; its messages still say accel."""
    state = json.loads(json.dumps(_fed(name, ROOMS).state_dict()))
    state["plr"]["state"]["levels"] = "none"
    with pytest.raises(CheckpointError, match=f"^{name}: state entry 'levels' must be a list") as caught:
        make_teacher(name, ROOMS).load_state_dict(state)
    assert name == "robust_plr" or "robust_plr" not in str(caught.value)


@pytest.mark.parametrize("name", CANONICAL)
def test_own_state_round_trips(name):
    """The checks above refuse nothing legitimate: a teacher's own JSON state loads and continues alike."""
    saved = _fed(name, MIXED, episodes=20, seed=3)
    restored = make_teacher(name, MIXED, seed=9)
    restored.load_state_dict(json.loads(json.dumps(saved.state_dict())))
    assert _snapshot(restored) == _snapshot(saved)
    continued = [saved.sample_level()[0].tolist() for _ in range(5)]
    assert continued == [restored.sample_level()[0].tolist() for _ in range(5)]


@pytest.mark.parametrize("name", CANONICAL)
@pytest.mark.parametrize(
    "key, value", [("episodes_observed", -3), ("frames_observed", 2.5), ("episodes_observed", True)]
)
def test_a_state_with_impossible_counters_is_refused(name, key, value):
    state = json.loads(json.dumps(_fed(name, ROOMS, seed=1).state_dict()))
    state[key] = value
    teacher = _fed(name, ROOMS)
    before = _snapshot(teacher)
    with pytest.raises(CheckpointError, match=f"{key} must be a whole number ≥ 0, got {value!r}"):
        teacher.load_state_dict(state)
    assert _snapshot(teacher) == before


def test_space_defaults_declared_under_an_alias_apply_and_unknown_keys_are_named():
    """A file's ``[teacher_defaults.ic]`` means the incremental curriculum; a misspelt key would
    otherwise be kept and never used without a word."""
    aliased = TaskSpace(
        [Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7, teacher_defaults={"ic": {"window_frames": 5}}
    )
    assert make_teacher("incremental", aliased).window_frames == 5
    assert make_teacher("ic", aliased).window_frames == 5
    misspelt = TaskSpace(
        [Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7, teacher_defaults={"curat": {"rounds": 3}}
    )
    with pytest.warns(UserWarning, match=r"teacher_defaults for \['curat'\], which name no known teacher"):
        make_teacher("dr", misspelt)
    twice = TaskSpace(
        [Axis("rooms", 1, 4, kind="int")],
        solved_threshold=0.7,
        teacher_defaults={"ic": {"window_frames": 5}, "incremental": {"window_frames": 6}},
    )
    with pytest.raises(
        ValueError, match=r"declares teacher_defaults for 'incremental' twice, under \['ic', 'incremental'\]"
    ):
        make_teacher("ic", twice)


def test_bad_seeds_counts_and_scores_name_the_teacher_and_value():
    with pytest.raises(ValueError, match=r"domain_randomization: seed must be a non-negative integer or None, got -1"):
        make_teacher("dr", ROOMS, seed=-1)  # was numpy's bare "expected non-negative integer"
    with pytest.raises(ValueError, match=r"sample_batch: n must be a non-negative integer, got -1"):
        make_teacher("dr", ROOMS).sample_batch(-1)
    plr = make_teacher("robust_plr", ROOMS, seed=0)
    task, seed = plr.sample_level()
    episode = Episode(task, 0.5, 10, seed)
    plr.observe(episode)
    plr.observe_score(episode, np.float32(0.25))  # any number, 0-d arrays included
    for bad in ("x", True, float("nan")):
        with pytest.raises(ValueError, match=r"a learner score must be a finite number"):
            plr.observe_score(episode, bad)
