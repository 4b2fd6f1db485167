"""Bad input to the console scripts is one ``<prog>: error: ...`` line naming the bad value and
what was expected (exit status 2), never a traceback. Every case fails before any training."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torchrl")

from agents_torchrl import cli  # noqa: E402
from agents_torchrl.checkpoint import (  # noqa: E402
    RESUMABLE_SETTINGS,
    check_resume_config,
    config_differences,
    config_hash,
    load_checkpoint,
    save_checkpoint,
)
from agents_torchrl.config import TrainConfig, check_env_id  # noqa: E402
from agents_torchrl.presets import as_float, as_int  # noqa: E402
from curriculum_envs.errors import CheckpointError, UnknownNameError  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


SAFE = ("--max-updates", "0", "--logger", "none", "--no-progress")
"""Appended to every curate-train call: should a check regress, the run ends at once instead of training."""


def train_cli(*argv: str) -> int:
    return cli.main([*argv, *SAFE])


def one_error_line(capsys: pytest.CaptureFixture[str], prog: str = "curate-train") -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{prog}: error: ") and "\n" not in err and "Traceback" not in err, err
    return err


# ------------------------------------------------------------------------ 1. teacher settings
def test_unknown_teacher_setting_is_a_usage_error(tmp_path, capsys):
    argv = ["--env", "CurriculumMultiRoom-v0", "--teacher-kwargs", '{"bogus": 1}', "--out", str(tmp_path / "r")]
    assert train_cli(*argv) == 2
    err = one_error_line(capsys)
    assert "'bogus'" in err and "teacher 'curate' has no setting" in err and "window_frames" in err


def test_teacher_kwargs_must_be_a_json_object(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        train_cli("--teacher-kwargs", "[1]", "--out", str(tmp_path / "r"))
    assert exit_info.value.code == 2
    assert "--teacher-kwargs: expected a JSON object" in capsys.readouterr().err


def test_an_unknown_teacher_setting_is_a_type_error_of_the_package():
    from curriculum_envs.errors import CurriculumEnvsError, UnknownSettingError
    from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE
    from curriculum_envs.teachers import make_teacher

    with pytest.raises(UnknownSettingError) as raised:
        make_teacher("curate", MULTIROOM_TASK_SPACE, bogus=1)
    assert isinstance(raised.value, TypeError) and isinstance(raised.value, CurriculumEnvsError)


# ------------------------------------------------------------------------ 2. render levels
def test_render_levels_unknown_game_is_a_usage_error(tmp_path, capsys):
    from curriculum_envs.procgen_suite import render_levels

    assert render_levels.main(["--game", "Nope", "--out", str(tmp_path / "x.png")]) == 2
    err = one_error_line(capsys, "curate-render-levels")
    assert "'Nope'" in err and "Leaper" in err and "Maze" in err
    assert not (tmp_path / "x.png").exists()


def test_render_levels_negative_max_is_a_usage_error(capsys):
    from curriculum_envs.procgen_suite import render_levels

    with pytest.raises(SystemExit) as exit_info:
        render_levels.main(["--max", "-1"])
    assert exit_info.value.code == 2
    assert "--max must be a non-negative integer, got -1" in capsys.readouterr().err


# ------------------------------------------------------------------------ 3. env ids
@pytest.mark.parametrize("extra", [[], ["--preset", "multiroom"]])
def test_misspelt_env_id_is_reported_as_unknown_with_suggestion(tmp_path, capsys, extra):
    assert train_cli("--env", "CurriculumMultiRom-v0", *extra, "--out", str(tmp_path / "r")) == 2
    err = one_error_line(capsys)
    assert "unknown env id 'CurriculumMultiRom-v0'" in err and "did you mean 'CurriculumMultiRoom-v0'" in err
    assert "CurriculumLeaper-v0" in err and "preset" not in err


def test_check_env_id_accepts_registered_ids_and_lists_curriculum_ids():
    check_env_id("CurriculumMultiRoom-v0")
    check_env_id("CartPole-v1")  # any registered gym id trains with an explicit preset
    with pytest.raises(UnknownNameError, match=r"unknown env id 'Nope-v0' \(curriculum ids: .*CurriculumMultiRoom-v0"):
        check_env_id("Nope-v0")


def test_console_script_prints_no_traceback_for_a_misspelt_env(tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "agents_torchrl.cli",
            "--env",
            "CurriculumMultiRom-v0",
            "--out",
            str(tmp_path / "r"),
            *SAFE,
        ],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("curate-train: error: unknown env id"), done.stderr


# ------------------------------------------------------------------------ 4. typed overrides
@pytest.mark.parametrize(
    "override, expected",
    [
        ("ppo.lr=abc", "ppo.lr must be a number (e.g. 3e-4), got 'abc'"),
        ("ppo.num_envs=2.5", "ppo.num_envs must be an integer, got 2.5"),
        ("eval_episodes=many", "eval_episodes must be an integer, got 'many'"),
        ("time_limit=soon", "time_limit (seconds) must be a number (e.g. 3e-4), got 'soon'"),
        ("teacher_kwargs=3", "teacher_kwargs must be a mapping"),
    ],
)
def test_set_with_a_wrong_type_names_the_key_and_the_type(tmp_path, capsys, override, expected):
    assert train_cli("--set", override, "--out", str(tmp_path / "r")) == 2
    assert expected in one_error_line(capsys)


def test_number_coercion_golden():
    assert as_int(8, "k") == 8 and as_int("8", "k") == 8 and as_int(1e8, "k") == 100_000_000
    assert as_int("1e3", "k") == 1000 and as_float("3e-4", "k") == 3e-4 and as_float(2, "k") == 2.0
    for bad in (True, 2.5, "2.5", "x", None, [1]):
        with pytest.raises(ValueError, match="^k must be an integer"):
            as_int(bad, "k")
    for bad in (False, "x", None, [1]):
        with pytest.raises(ValueError, match="^k must be a number"):
            as_float(bad, "k")


# ------------------------------------------------------------------------ 5./6. resume checks
@pytest.fixture()
def dr_run(tmp_path: Path) -> tuple[Path, dict]:
    """A run directory as a domain-randomization run leaves it (checkpoint of an untrained agent:
    the resume checks read only trainer.json and config.json)."""
    run = tmp_path / "run"
    resolved = TrainConfig(env="CurriculumMultiRoom-v0", teacher="dr", out=str(run)).resolve()
    run.mkdir()
    (run / "config.json").write_text(json.dumps(resolved))
    save_checkpoint(
        run, model={"agent": {}}, teacher=None, trainer={"config_hash": config_hash(resolved), "config": resolved}
    )
    return run, resolved


def test_resume_with_another_teacher_names_the_differing_keys(dr_run, capsys):
    run, _ = dr_run
    assert train_cli("--resume", str(run), "--teacher", "curate", "--set", "ppo.lr=1e-3", "--frames", "5") == 2
    err = one_error_line(capsys)
    assert "teacher: 'dr' in the checkpoint, 'curate' now" in err
    assert "ppo.lr: 0.0001 in the checkpoint, 0.001 now" in err
    assert "frames" not in err.split("(only")[0]  # frames may change: not listed as a difference
    assert (
        "only frames, max_updates, time_limit, device, workers, threads, logger, progress and "
        "checkpoint_every may change"
    ) in err


def test_resume_check_allows_exactly_the_resumable_settings(dr_run):
    run, resolved = dr_run
    changed = dict(
        resolved,
        frames=5,
        max_updates=3,
        time_limit=60.0,
        device="cuda",
        workers=16,
        threads=1,
        logger="none",
        progress=False,
        checkpoint_every=2,
    )
    assert set(RESUMABLE_SETTINGS) <= set(changed) and all(changed[k] != resolved[k] for k in RESUMABLE_SETTINGS)
    check_resume_config(run, changed)  # no error
    for key, value in (("seed", 1), ("eval_episodes", 7), ("teacher_kwargs", {"seed": 3})):
        with pytest.raises(CheckpointError, match=f"{key}"):
            check_resume_config(run, dict(resolved, **{key: value}))


def test_load_checkpoint_names_differences_when_given_the_config(dr_run):
    run, resolved = dr_run
    with pytest.raises(CheckpointError, match=r"seed: 0 in the checkpoint, 4 now"):
        load_checkpoint(run, expected_config=dict(resolved, seed=4))
    with pytest.raises(
        CheckpointError, match=r"config hash .* may change\)$"
    ):  # hash only: still lists what may change
        load_checkpoint(run, expected_config_hash="0" * 64)


def test_config_differences_golden():
    saved = {"teacher": "dr", "ppo": {"lr": 1e-4, "epochs": 4}, "teacher_kwargs": {}, "frames": 5, "out": "a"}
    now = {
        "teacher": "curate",
        "ppo": {"lr": 1e-4, "epochs": 3},
        "teacher_kwargs": {"rounds": 2},
        "frames": 9,
        "out": "b",
    }
    assert config_differences(saved, now) == [
        "ppo.epochs: 4 in the checkpoint, 3 now",
        "teacher: 'dr' in the checkpoint, 'curate' now",
        "teacher_kwargs.rounds: unset in the checkpoint, 2 now",
    ]


def test_binary_trainer_json_is_reported_as_not_utf8_json(dr_run, capsys):
    run, _ = dr_run
    trainer_json = run / "checkpoint" / "trainer.json"
    trainer_json.write_bytes(b"\xfe\x00\xff\x00 not json")  # json.loads(bytes) would guess UTF-16
    with pytest.raises(CheckpointError, match="not valid") as info:
        load_checkpoint(run)
    assert str(trainer_json) in str(info.value) and "utf-16" not in str(info.value)
    assert train_cli("--resume", str(run)) == 2
    err = one_error_line(capsys)
    assert str(trainer_json) in err and "not valid" in err


def test_binary_config_json_names_the_file(dr_run, capsys):
    run, _ = dr_run
    (run / "config.json").write_bytes(b"\xff\xfe\x00garbage")
    assert train_cli("--resume", str(run)) == 2
    err = one_error_line(capsys)
    assert str(run / "config.json") in err and "not valid" in err


# ------------------------------------------------------------------------ 7. demos
def test_demo_trace_shows_its_last_entry_once():
    from agents_torchrl.demo import thin_trace

    trace = [(u, [u / 10]) for u in range(1, 14)]
    assert [u for u, _ in thin_trace(trace)] == [1, 3, 5, 7, 9, 11, 13]
    assert [u for u, _ in thin_trace(trace[: 16 - 3] + [(14, [0]), (15, [0]), (16, [0])])] == [
        1,
        3,
        5,
        7,
        9,
        11,
        13,
        15,
        16,
    ]
    assert thin_trace(trace[:8]) == trace[:8]
    for n in range(1, 60):
        units = [u for u, _ in thin_trace([(u, None) for u in range(n)])]
        assert units[-1] == n - 1 and len(units) == len(set(units)) and len(units) <= 9


def test_curate_demo_help_says_what_make_demo_runs(capsys, repo_root):
    from curriculum_envs import demo

    recipe = (repo_root / "Makefile").read_text().split("\ndemo:", 1)[1].splitlines()[1]
    assert "agents_torchrl.demo" in recipe  # what `make demo` really runs
    with pytest.raises(SystemExit):
        demo.main(["--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "curate-demo" in help_text and "simulated student" in help_text
    assert "`make demo` runs the other demo, python -m agents_torchrl.demo" in help_text


# ------------------------------------------------------------------------ 8. values the trainer took raw
@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--set", "seed=-1"], "seed must be a non-negative integer, got -1"),
        (["--seed", "-3"], "seed must be a non-negative integer, got -3"),
        (["--frames", "nan"], "--frames must be a positive whole number of frames (f_max, e.g. 1e8), got nan"),
        (["--frames", "inf"], "--frames must be a positive whole number of frames (f_max, e.g. 1e8), got inf"),
        (["--frames", "0"], "--frames must be a positive whole number of frames (f_max, e.g. 1e8), got 0.0"),
        (["--set", "teacher=5"], "teacher must be a teacher name (text), got 5; known teachers: accel"),
        (["--device", "bogus"], "device 'bogus' is not a torch device: expected e.g. 'cpu', 'cuda', 'cuda:1' or 'mps'"),
        (["--set", "device=bogus"], "device 'bogus' is not a torch device"),
        (["--set", "env_kwargs.bogus=1"], "BatchedMultiRoom got unknown arguments ['bogus']; it takes MiniGrid's"),
        (
            ["--set", "env_kwargs.bogus=1", "--set", "env_kwargs.backend=minigrid"],
            "ParametricMultiRoom-v0 takes no setting 'bogus'; it accepts ['agent_pov', ",
        ),
    ],
)
def test_bad_values_name_the_key_and_what_it_takes(tmp_path, capsys, argv, expected):
    assert train_cli("--env", "CurriculumMultiRoom-v0", *argv, "--out", str(tmp_path / "r")) == 2
    err = one_error_line(capsys)
    assert expected in err, err
    if "device" in expected:
        assert "cpu, cuda" in err  # torch's device types are listed
    assert not (tmp_path / "r").exists()  # refused before any run file was written


@pytest.mark.parametrize(
    "key, value, expected",
    [
        ("updates", "x", "state entry 'updates' must be an integer ≥ 0, got 'x'"),
        ("updates", -5, "state entry 'updates' must be an integer ≥ 0, got -5"),
        ("updates", 10**30, "state entry 'updates' must be below 2**63, got " + str(10**30)),
        ("frames", 1.5, "state entry 'frames' must be an integer ≥ 0, got 1.5"),
        ("solved", "no", "state entry 'solved' must be true or false, got 'no'"),
        (
            "target_return",
            "high",
            "state entry 'target_return' must be a finite number of magnitude ≤ 1e+110, got 'high'",
        ),
        (
            "target_return",
            1e300,
            "state entry 'target_return' must be a finite number of magnitude ≤ 1e+110, got 1e+300",
        ),
        ("frames_to_solve", -1, "state entry 'frames_to_solve' must be an integer ≥ 0, got -1"),
    ],
)
def test_bad_counter_in_trainer_json_names_the_file_and_key(dr_run, capsys, key, value, expected):
    from agents_torchrl import checkpoint

    run, _ = dr_run
    trainer_json = run / "checkpoint" / "trainer.json"
    original = trainer_json.read_text()
    record = json.loads(original)
    record[key] = value
    trainer_json.write_text(json.dumps(record))  # edited: its own checksum no longer matches
    assert train_cli("--resume", str(run)) == 2
    assert "trainer.json does not match its own checksum" in one_error_line(capsys)
    record["record_sha256"] = checkpoint._record_digest(record)  # edited and re-hashed on purpose
    trainer_json.write_text(json.dumps(record))
    try:
        assert train_cli("--resume", str(run)) == 2
        err = one_error_line(capsys)
    finally:
        trainer_json.write_text(original)
    assert f"checkpoint file {trainer_json}: {expected}" in err, err
