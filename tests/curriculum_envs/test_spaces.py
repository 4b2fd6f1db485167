"""TaskSpace / Axis: declaration, validation errors, sampling, Gaussian approximation, files."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from curriculum_envs import Axis, InvalidTaskError, TaskSpace, TaskSpaceError


@pytest.fixture
def mixed() -> TaskSpace:
    return TaskSpace(
        [
            Axis("lanes", 0, 3, kind="int", description="road lanes"),
            Axis("speed", 0.5, 2.0, kind="float", step=0.25, description="car speed"),
        ],
        solved_threshold=8.0,
        train_solved_threshold=6.0,
        name="Mixed",
        teacher_defaults={"curate": {"samples_per_round": 16}},
    )


def test_easiest_target_and_thresholds(mixed):
    np.testing.assert_array_equal(mixed.easiest, [0, 0.5])
    np.testing.assert_array_equal(mixed.target_task, [3, 2.0])
    assert mixed.effective_train_threshold == 6.0
    declared = TaskSpace(mixed.axes, target=(2, 1.5), solved_threshold=8.0)
    np.testing.assert_array_equal(declared.target_task, [2, 1.5])
    assert declared.effective_train_threshold == 8.0


def test_validate_accepts_arrays_lists_and_dicts(mixed):
    for task in ([1, 0.75], np.array([1.0, 0.75]), {"speed": 0.75, "lanes": 1}):
        np.testing.assert_array_equal(mixed.validate(task), [1.0, 0.75])
    assert mixed.as_mapping([2, 1.0]) == {"lanes": 2, "speed": 1.0}
    assert isinstance(mixed.as_mapping([2, 1.0])["lanes"], int)


@pytest.mark.parametrize(
    "task, message",
    [
        ([1], r"shape \(1,\).*2 values"),
        ([1, 2, 3], r"shape \(3,\)"),
        ([4, 1.0], r"'lanes' got 4.*\[0, 3\]"),
        ([1, 2.5], r"'speed' got 2.5.*\[0.5, 2\]"),
        ([1.5, 1.0], r"'lanes' is an integer axis and got 1.5"),
        ([float("nan"), 1.0], r"'lanes' got nan.*finite"),
        ([1, float("inf")], r"'speed' got inf"),
        ({"lanes": 1}, r"\{'lanes': 1\}: missing axes \['speed'\]; expected"),
        ([True, 1.0], r"holds a boolean"),
        ({"lanes": True, "speed": 1.0}, r"holds a boolean"),
        (np.array([True, False]), r"holds a boolean"),
        ({"lanes": 1, "speed": 1, "wind": 0}, r"0\}: unknown axes \['wind'\]; expected"),
        ("hard", r"array, list or dict"),
        (None, r"array, list or dict of numbers for axes \['lanes', 'speed'\], got None"),
        ([["a", "b"]], r"not numeric"),
    ],
)
def test_validation_errors_name_axis_and_value(mixed, task, message):
    with pytest.raises(InvalidTaskError, match=message):
        mixed.validate(task)
    assert not mixed.contains(task)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(name="x", low=0, high=1, kind="categorical"), r"'x': unknown axis type 'categorical'"),
        (dict(name="x", low=2, high=1), r"'x': low \(2\) must not exceed high \(1\)"),
        (dict(name="x", low=float("nan"), high=1), r"'x': low must be finite"),
        (dict(name="x", low=0, high=1.5, kind="int"), r"'x': an integer axis needs a whole-number high"),
        (dict(name="x", low=0, high=1, step=0), r"'x': step must be positive"),
        (dict(name="", low=0, high=1), r"non-empty string"),
        (dict(name="x", low="0", high=1), r"'x': low must be a number, got '0'"),
    ],
)
def test_malformed_axis_declarations(kwargs, message):
    with pytest.raises(TaskSpaceError, match=message):
        Axis(**kwargs)


def test_malformed_space_declarations():
    with pytest.raises(TaskSpaceError, match="at least one axis"):
        TaskSpace([])
    with pytest.raises(TaskSpaceError, match=r"repeated: \['a'\]"):
        TaskSpace([Axis("a", 0, 1), Axis("a", 0, 2)])
    with pytest.raises(InvalidTaskError, match=r"target: axis 'a' got 3"):
        TaskSpace([Axis("a", 0, 1)], target=(3,))
    with pytest.raises(TaskSpaceError, match="solved_threshold must be finite"):
        TaskSpace([Axis("a", 0, 1)], solved_threshold=float("nan"))
    with pytest.raises(TaskSpaceError, match=r"unknown task-space keys \['axis'\]"):
        TaskSpace.from_dict({"axis": []})
    with pytest.raises(TaskSpaceError, match=r"unknown keys \['hi'\]"):
        TaskSpace.from_dict({"axes": [{"name": "a", "low": 0, "hi": 1}]})
    with pytest.raises(TaskSpaceError, match="missing 'high'"):
        TaskSpace.from_dict({"axes": [{"name": "a", "low": 0}]})
    with pytest.raises(TaskSpaceError, match=r"axis 'a': expected a mapping of its low, high.*got \[0, 1\]"):
        TaskSpace.from_dict({"axes": {"a": [0, 1]}})
    with pytest.raises(TaskSpaceError, match=r"axis 'name': expected a mapping.*got 'a'"):
        TaskSpace.from_dict({"axes": {"name": "a", "low": 0, "high": 1}})  # one axis written as the mapping
    # each must fail with an error naming the bad value, not pass silently or raise a bare TypeError
    with pytest.raises(TaskSpaceError, match=r"got one Axis: write TaskSpace\(\[Axis"):
        TaskSpace(Axis("a", 0, 3))
    with pytest.raises(TaskSpaceError, match=r"name must be text, got 5"):
        TaskSpace.from_dict({"axes": [{"name": "a", "low": 0, "high": 1}], "name": 5})
    with pytest.raises(TaskSpaceError, match=r"axis 'a': description must be text, got 5"):
        TaskSpace.from_dict({"axes": [{"name": "a", "low": 0, "high": 1, "description": 5}]})
    with pytest.raises(TaskSpaceError, match=r"axis 'a' declares another name, 'b'"):
        TaskSpace.from_dict({"axes": {"a": {"name": "b", "low": 0, "high": 1}}})
    with pytest.raises(
        TaskSpaceError, match=r"teacher_defaults\['curate'\] must be a mapping of that teacher's settings, got 3"
    ):
        TaskSpace.from_dict({"axes": [{"name": "a", "low": 0, "high": 1}], "teacher_defaults": {"curate": 3}})
    with pytest.raises(InvalidTaskError, match=r"unknown axes \['b'\]"):  # was dropped
        TaskSpace.from_dict({"axes": [{"name": "a", "low": 0, "high": 3}], "target": {"a": 1, "b": 2}})
    # a number as the target of a one-axis space, as the constructor takes it (was a TypeError)
    assert TaskSpace.from_dict({"axes": [{"name": "a", "low": 0, "high": 3}], "target": 2}).target == (2.0,)


def test_a_declaration_file_error_names_the_file(tmp_path):
    empty = tmp_path / "space.yaml"
    empty.write_text("")
    with pytest.raises(TaskSpaceError, match=r"space.yaml: a task-space declaration must be a mapping"):
        TaskSpace.from_file(empty)
    bad = tmp_path / "space.json"
    bad.write_text('{"axes": [{"name": "a", "low": 2, "high": 1}]}')
    with pytest.raises(TaskSpaceError, match=r"space.json: axis 'a': low \(2\) must not exceed high \(1\)"):
        TaskSpace.from_file(bad)


def test_sample_rejects_a_seed_or_a_negative_count(mixed):
    with pytest.raises(TypeError, match=r"rng must be a numpy Generator.*got 0"):
        mixed.sample(0, 2)
    with pytest.raises(ValueError, match=r"n must be None or a non-negative integer, got -1"):
        mixed.sample(np.random.default_rng(0), -1)
    assert mixed.sample(np.random.default_rng(0), 0).shape == (0, 2)


def test_sample_clip_discretize(mixed):
    rng = np.random.default_rng(0)
    samples = mixed.sample(rng, 2000)
    assert samples.shape == (2000, 2)
    assert all(mixed.contains(s) for s in samples[:200])
    assert set(np.unique(samples[:, 0])) == {0.0, 1.0, 2.0, 3.0}  # discrete-uniform, ends included
    counts = np.bincount(samples[:, 0].astype(int))
    assert counts.min() > 400  # roughly uniform over 4 values
    assert samples[:, 1].min() >= 0.5 and samples[:, 1].max() <= 2.0
    assert mixed.sample(rng).shape == (2,)
    np.testing.assert_array_equal(mixed.clip([-1, 5.0]), [0, 2.0])
    np.testing.assert_array_equal(mixed.discretize([1.6, 0.61]), [2, 0.61])
    np.testing.assert_array_equal(mixed.discretize(np.array([[3.7, 0.0]])), [[3, 0.5]])
    with pytest.raises(InvalidTaskError, match="NaN"):
        mixed.clip([np.nan, 1.0])


def test_same_seed_same_samples(mixed):
    a = mixed.sample(np.random.default_rng(42), 10)
    b = mixed.sample(np.random.default_rng(42), 10)
    np.testing.assert_array_equal(a, b)


def test_uniform_gaussian_matches_uniform_moments(mixed):
    mean, cov = mixed.uniform_gaussian()
    np.testing.assert_allclose(mean, [1.5, 1.25])
    # discrete uniform over 4 values: (4² − 1)/12 = 1.25; continuous width 1.5: 1.5²/12
    np.testing.assert_allclose(np.diag(cov), [1.25, 1.5**2 / 12])
    assert cov[0, 1] == 0.0
    samples = mixed.sample(np.random.default_rng(1), 40000)
    np.testing.assert_allclose(samples.var(axis=0), np.diag(cov), rtol=0.05)
    fixed = TaskSpace([Axis("a", 2, 2)])
    assert fixed.uniform_gaussian()[1][0, 0] > 0  # stays positive definite


def test_gymnasium_space_view(mixed):
    box = mixed.to_gymnasium_space()
    assert isinstance(box, gym.spaces.Box) and box.shape == (2,)
    assert box.contains(mixed.target_task.astype(np.float32))
    np.testing.assert_array_equal(mixed.normalize(mixed.target_task), [1, 1])
    np.testing.assert_array_equal(mixed.normalize(mixed.easiest), [0, 0])


def test_dict_round_trip_and_json(mixed):
    data = mixed.to_dict()
    json.dumps(data)
    assert TaskSpace.from_dict(data) == mixed
    assert TaskSpace.from_dict(json.loads(json.dumps(data))) == mixed


def test_files_toml_yaml_json(tmp_path, mixed):
    toml_text = """
name = "Mixed"
solved_threshold = 8.0
train_solved_threshold = 6.0

[[axes]]
name = "lanes"
low = 0
high = 3
type = "integer"
description = "road lanes"

[[axes]]
name = "speed"
low = 0.5
high = 2.0
kind = "continuous"
step = 0.25
description = "car speed"

[teacher_defaults.curate]
samples_per_round = 16
"""
    (tmp_path / "space.toml").write_text(toml_text)
    assert TaskSpace.from_file(tmp_path / "space.toml") == mixed
    yaml_text = """
name: Mixed
solved_threshold: 8.0
train_solved_threshold: 6.0
axes:
  lanes: {low: 0, high: 3, kind: int, description: road lanes}
  speed: {low: 0.5, high: 2.0, step: 0.25, description: car speed}
teacher_defaults: {curate: {samples_per_round: 16}}
"""
    (tmp_path / "space.yaml").write_text(yaml_text)
    assert TaskSpace.from_file(tmp_path / "space.yaml") == mixed
    (tmp_path / "space.json").write_text(json.dumps(mixed.to_dict()))
    assert TaskSpace.from_file(tmp_path / "space.json") == mixed
    (tmp_path / "bad.toml").write_text("axes = [ {name = ")
    with pytest.raises(TaskSpaceError, match="bad.toml: cannot parse"):
        TaskSpace.from_file(tmp_path / "bad.toml")
    (tmp_path / "space.ini").write_text("")
    with pytest.raises(TaskSpaceError, match="unknown declaration format '.ini'"):
        TaskSpace.from_file(tmp_path / "space.ini")
    (tmp_path / "binary.toml").write_bytes(b"\xff\xfe\x00axes")
    with pytest.raises(TaskSpaceError, match="binary.toml: a task-space declaration must be UTF-8 text"):
        TaskSpace.from_file(tmp_path / "binary.toml")


@settings(max_examples=60, deadline=None)
@given(
    lows=st.lists(st.integers(-5, 5), min_size=1, max_size=4),
    widths=st.lists(st.integers(0, 6), min_size=4, max_size=4),
    kinds=st.lists(st.sampled_from(["int", "float"]), min_size=4, max_size=4),
    point=st.lists(st.floats(-20, 20, allow_nan=False), min_size=4, max_size=4),
)
def test_discretize_always_gives_a_valid_task(lows, widths, kinds, point):
    axes = [Axis(f"a{i}", lo, lo + w, kind=k) for i, (lo, w, k) in enumerate(zip(lows, widths, kinds))]
    space = TaskSpace(axes)
    task = space.discretize(point[: space.dim])
    assert space.contains(task)
    assert math.isclose(float(np.abs(task - space.clip(point[: space.dim])).max()), 0.0, abs_tol=0.5 + 1e-9)


def test_default_steps_are_one_on_integer_axes_and_a_tenth_of_a_float_axis():
    assert Axis("rooms", 1, 4, kind="int").step == 1.0
    assert Axis("pole_length", 0.25, 1.5).step == pytest.approx(0.125)
    assert Axis("fixed", 2.0, 2.0).step == 1.0
    assert Axis("speed", 0.0, 1.0, step=0.3).step == 0.3  # a declared step is kept
    space = TaskSpace([Axis("pole_length", 0.25, 1.5)])
    assert TaskSpace.from_dict(space.to_dict()) == space
    assert TaskSpace.from_dict({"axes": [{"name": "g", "low": 2, "high": 12}]}).steps.tolist() == [1.0]


def test_holds_is_true_only_for_what_validate_returns(mixed):
    clean = mixed.validate([1, 1.0])
    assert mixed.holds(clean) and mixed.holds(mixed.target_task) and mixed.holds(mixed.easiest)
    for task in (
        [1, 1.0],
        clean.astype(np.float32),
        np.array([4.0, 1.0]),
        np.array([1.5, 1.0]),
        np.array([np.nan, 1.0]),
        np.array([1.0, 1.0, 1.0]),
        np.array([[1.0, 1.0]]),
    ):
        assert not mixed.holds(task), task


# ------------------------------------------------------------------ hostile declarations
def test_a_key_given_twice_in_a_declaration_file_is_refused(tmp_path):
    (tmp_path / "space.json").write_text('{"axes": {"a": {"low": 0, "high": 1}, "a": {"low": 0, "high": 9}}}')
    with pytest.raises(TaskSpaceError, match=r"space.json: keys given more than once: \['a'\]"):
        TaskSpace.from_file(tmp_path / "space.json")
    (tmp_path / "space.yaml").write_text("axes:\n  a: {low: 0, high: 1}\n  a: {low: 0, high: 9}\n")
    with pytest.raises(TaskSpaceError, match=r"space.yaml: keys given more than once: \['a'\]"):
        TaskSpace.from_file(tmp_path / "space.yaml")


@pytest.mark.parametrize(
    "axis, message",
    [
        (dict(low=0, high=2**63 - 1, kind="int"), r"within ±2\*\*53"),
        (dict(low=-1e308, high=1e308), "magnitude ≤ 1e\\+300"),
        (dict(low=0, high=10**400), "integer of 401 digits"),
    ],
)
def test_bounds_that_sampling_cannot_use_are_refused(axis, message):
    with pytest.raises(TaskSpaceError, match=message):
        Axis("a", **axis)


def test_the_largest_accepted_bounds_sample():
    space = TaskSpace([Axis("i", -(2**53), 2**53, kind="int"), Axis("f", -1e300, 1e300)])
    assert space.contains(space.sample(np.random.default_rng(0)))


def test_text_is_no_task_value():
    space = TaskSpace([Axis("rooms", 1, 4, kind="int")])
    for task in (["3"], np.array(["3"]), ("3",)):
        with pytest.raises(InvalidTaskError, match="holds text"):
            space.validate(task)


def test_many_axes_are_checked_for_repeated_names_in_one_pass():
    axes = [Axis(f"a{i}", 0.0, 1.0) for i in range(20_000)]  # the quadratic check took minutes here
    with pytest.raises(TaskSpaceError, match=r"repeated: \['a0'\]"):
        TaskSpace([*axes, Axis("a0", 0.0, 1.0)])
