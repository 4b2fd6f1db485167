"""A teacher hosted in a Ray actor and shared by env workers in several processes.

One local Ray instance (2 CPUs) is started for the whole module. The workers play TaskEchoEnv,
whose return reveals the task it was played on, so the test can check that the shared teacher saw
every finished episode exactly once, attributed to the right task.

Nothing here can hang CI or leave Ray behind: every wait on Ray has a timeout (``ray.get(...,
timeout=)``, ``RemoteTeacher(timeout=)``, a per-test pytest timeout), the fixture shuts Ray down
whatever the tests did, and Ray's head processes started by ``ray.init`` share the fate of this
process (they exit with it even if pytest is killed).
"""

from __future__ import annotations

import doctest
import json
import os
import pickle
import subprocess
import sys
from collections import Counter
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

ray = pytest.importorskip("ray")

import curriculum_envs  # noqa: E402,F401
from curriculum_envs import CurriculumEnv, CurriculumVectorEnv, Episode, Teacher, make_teacher  # noqa: E402
from curriculum_envs.integrations import ray_teacher  # noqa: E402
from curriculum_envs.integrations.ray_teacher import RayTeacher, RemoteTeacher, TeacherActor, host_teacher  # noqa: E402
from curriculum_envs.teachers import DomainRandomization  # noqa: E402
from tests.toy_envs import ECHO_SPACE, TaskEchoEnv, echo_return  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
WAIT = 60.0
"""Seconds any single wait on Ray may take (a 2-core CI box needs a few at most)."""

pytestmark = pytest.mark.timeout(180)


class RecordingTeacher(DomainRandomization):
    """Domain randomization that keeps every episode it observed (built inside the actor)."""

    name = "recording"

    def __init__(self, space, *, seed=None, replay_every: int = 0) -> None:
        super().__init__(space, seed=seed)
        self.log: list[tuple[list[float], float, int | None, int | None]] = []
        self.replay_every = replay_every
        self.handed_out = 0

    def sample_level(self):
        self.handed_out += 1
        task = self.sample()
        if self.replay_every and self.handed_out % self.replay_every == 0:
            return task, 7  # "replay" level 7
        return task, None

    def is_replay_level(self, level_seed):
        return level_seed == 7

    def observe(self, episode: Episode) -> None:
        super().observe(episode)
        self.log.append((episode.task.tolist(), episode.episode_return, episode.level_seed, episode.episode_id))


@pytest.fixture(scope="module")
def cluster():
    """A fresh local Ray instance with 2 CPUs; its GCS address lets other drivers connect.

    ``address="local"`` starts a new instance even where ``RAY_ADDRESS`` points at a cluster.
    Ray workers import this module (the tasks and RecordingTeacher below) and tests.toy_envs by
    name: the repository root goes on their PYTHONPATH.
    """
    if ray.is_initialized():
        ray.shutdown()
    path = os.pathsep.join(p for p in (str(Path(__file__).parents[3]), os.environ.get("PYTHONPATH")) if p)
    try:
        ray.init(
            address="local",
            num_cpus=2,
            include_dashboard=False,
            log_to_driver=False,
            object_store_memory=100 * 1024**2,  # small: CI boxes often have a small /dev/shm
            runtime_env={"env_vars": {"PYTHONPATH": path}},
        )
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()


@ray.remote(num_cpus=1)
def play(handle, worker: int, autoreset_mode: str, steps: int, num_envs: int = 4) -> dict:
    """An env worker in its own process: its own CurriculumVectorEnv, the shared teacher behind it."""
    teacher = RemoteTeacher(handle, timeout=WAIT)
    envs = CurriculumVectorEnv([TaskEchoEnv] * num_envs, teacher, autoreset_mode=autoreset_mode, seed=worker)
    _, infos = envs.reset(seed=100 + worker)
    level_of = {}  # episode id -> level seed, learned while the episode runs
    finished = []
    rng = np.random.default_rng(worker)
    for _ in range(steps):
        level_of.update(zip(infos["episode_id"].tolist(), infos["level_seed"].tolist()))
        _, _, _, _, infos = envs.step(rng.integers(0, 2, num_envs))
        if "episode_return" in infos:
            for i in np.flatnonzero(infos["_episode_return"]):
                episode_id = int(infos["finished_episode_id"][i])
                task, episode_return = infos["episode_task"][i].tolist(), float(infos["episode_return"][i])
                finished.append((task, episode_return, level_of[episode_id], episode_id))
        level_of.update(zip(infos["episode_id"].tolist(), infos["level_seed"].tolist()))
    teacher.flush()
    envs.close()
    return {"pid": os.getpid(), "finished": finished, "sent": teacher.episodes_observed}


def test_module_doctests(cluster):
    failures, tried = doctest.testmod(ray_teacher)
    assert tried > 0 and failures == 0


def test_workers_in_two_processes_share_one_teacher(cluster):
    handle = RayTeacher.remote(RecordingTeacher, ECHO_SPACE.to_dict(), seed=0)
    reports = ray.get(
        [
            play.remote(handle, 0, AutoresetMode.NEXT_STEP.value, steps=150),
            play.remote(handle, 1, AutoresetMode.SAME_STEP.value, steps=150),
        ],
        timeout=2 * WAIT,
    )
    pids = {report["pid"] for report in reports}
    assert len(pids) == 2 and os.getpid() not in pids
    played = [tuple(map(_hashable, episode)) for report in reports for episode in report["finished"]]
    remote = RemoteTeacher(handle, timeout=WAIT)
    observed = [tuple(map(_hashable, episode)) for episode in remote.call("log")]
    assert all(len(report["finished"]) > 50 for report in reports)
    assert all(report["sent"] == len(report["finished"]) for report in reports)
    # every finished episode exactly once, with the task it was played on; the actor keeps each
    # client's episode ids apart (client number << 40), the clients number theirs from 0
    assert Counter((*episode[:-1], episode[-1] % 2**40) for episode in observed) == Counter(played)
    assert len(set(observed)) == len(observed)
    for task, episode_return, _, _ in observed:
        assert episode_return == echo_return(np.array(task))
    assert remote.counts()[0] == len(played) == remote.describe()["episodes"]
    ray.kill(handle)


def _hashable(value):
    return tuple(value) if isinstance(value, list) else value


def test_remote_teacher_is_a_teacher(cluster):
    remote = host_teacher("dr", ECHO_SPACE, seed=3, timeout=WAIT)
    local = make_teacher("dr", ECHO_SPACE, seed=3)
    assert isinstance(remote, Teacher) and remote.name == "domain_randomization" and remote.space == ECHO_SPACE
    np.testing.assert_array_equal(remote.sample_batch(5), local.sample_batch(5))
    assert remote.sample().shape == (1,) and remote.sample_batch(0).shape == (0, 1)
    # checkpoints round-trip through the actor
    state = remote.state_dict()
    json.dumps(state)
    first = remote.sample_batch(4)
    remote.load_state_dict(state)
    np.testing.assert_array_equal(remote.sample_batch(4), first)
    # reseed reaches the shared teacher only when asked to
    remote.reseed(11)
    assert remote.state_dict()["rng"] != make_teacher("dr", ECHO_SPACE, seed=11).state_dict()["rng"]
    forwarding = RemoteTeacher(remote.handle, forward_reseed=True, timeout=WAIT)
    forwarding.reseed(11)
    np.testing.assert_array_equal(forwarding.sample_batch(3), make_teacher("dr", ECHO_SPACE, seed=11).sample_batch(3))
    # fire-and-forget calls are applied in order; errors in the actor surface in the caller
    remote.observe(Episode(np.array([2.0]), 20.0, length=4))
    remote.abandon(np.array([2.0]))
    remote.flush()
    assert remote.counts() == (1, 4) and remote.episodes_observed == 1
    with pytest.raises(AttributeError):
        remote.call("no_such_method")
    # it pickles as its handle (so it can travel to other workers), keeping its options
    clone = pickle.loads(pickle.dumps(remote))
    assert clone.counts() == (1, 4) and clone.timeout == WAIT and not clone.forward_reseed
    with pytest.raises(ValueError, match="timeout"):
        RemoteTeacher(remote.handle, timeout=0)
    ray.kill(remote.handle)


def test_named_actor_single_env_and_replay_flags(cluster):
    first = host_teacher(
        RecordingTeacher, ECHO_SPACE, teacher_kwargs={"replay_every": 2}, name="echo-teacher", timeout=WAIT
    )
    # the same arguments (from another driver or worker) attach to the running actor...
    again = host_teacher(
        RecordingTeacher, ECHO_SPACE, teacher_kwargs={"replay_every": 2}, name="echo-teacher", timeout=WAIT
    )
    assert again.name == "recording" and again.handle == first.handle
    assert host_teacher("recording", ECHO_SPACE, name="echo-teacher", timeout=WAIT).handle == first.handle
    # ...other ones are refused, naming what differs, instead of silently reusing it
    with pytest.raises(
        ray_teacher.TeacherMismatchError, match=r"teacher 'recording' \(asked for 'domain_randomization'\)"
    ):
        host_teacher("dr", ECHO_SPACE, name="echo-teacher", timeout=WAIT)
    other_space = curriculum_envs.multiroom.MULTIROOM_TASK_SPACE
    with pytest.raises(
        ray_teacher.TeacherMismatchError, match=r"task space .*asked for 'MultiRoom' with axes \['rooms'\]"
    ):
        host_teacher(RecordingTeacher, other_space, name="echo-teacher", timeout=WAIT)
    with pytest.raises(ray_teacher.TeacherMismatchError, match=r"seed None \(asked for 5\)"):
        host_teacher(RecordingTeacher, ECHO_SPACE, seed=5, name="echo-teacher", timeout=WAIT)
    with pytest.raises(
        ray_teacher.TeacherMismatchError, match=r"teacher_kwargs \{'replay_every': 2\} \(asked for \{\}\)"
    ):
        host_teacher(RecordingTeacher, ECHO_SPACE, teacher_kwargs={}, name="echo-teacher", timeout=WAIT)
    env = CurriculumEnv(TaskEchoEnv(), teacher=RemoteTeacher.from_name("echo-teacher", timeout=WAIT))
    replays = []
    for episode in range(6):
        _, info = env.reset(seed=episode if episode == 0 else None)
        replays.append(info["replay"])
        assert (info["level_seed"] == 7) == info["replay"]
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(0)
            done = terminated or truncated
    assert replays == [False, True] * 3
    env.teacher.flush()
    assert first.counts()[0] == 6 == len(first.call("log"))
    ray.kill(first.handle)


def test_make_vec_with_a_remote_teacher(cluster):
    teacher = host_teacher("curate", curriculum_envs.multiroom.MULTIROOM_TASK_SPACE, seed=0, timeout=WAIT)
    envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, teacher=teacher)
    envs.reset(seed=0)
    for _ in range(90):  # past the 80-step horizon
        envs.step(envs.action_space.sample())
    teacher.flush()
    assert teacher.counts()[0] == envs.episodes_finished >= 2
    envs.close()
    ray.kill(teacher.handle)


def test_actor_body_runs_without_ray():
    host = TeacherActor("dr", ECHO_SPACE, seed=0)
    task, level_seed, replay = host.sample_level()
    assert len(task) == 1 and level_seed is None and replay is False
    assert host.observe([Episode(np.array(task), 10.0, 3)]) == 1 and host.counts() == (1, 3)
    assert host.call("episodes_observed") == 1
    # what host_teacher compares a running named actor against: the registered name, not "dr"
    assert host.created_with() == {
        "creation_id": None,
        "teacher": "domain_randomization",
        "space": ECHO_SPACE.to_dict(),
        "teacher_kwargs": {},
        "seed": 0,
    }


def test_an_offered_fresh_seed_reaches_the_hosted_teacher(cluster):
    """offer_fresh_seed on the client goes with its next sample_level: a hosted Robust PLR
    names its new level with it, as a local one does."""
    teacher = host_teacher("robust_plr", ECHO_SPACE, seed=0, timeout=WAIT)
    teacher.offer_fresh_seed(4242)
    task, seed = teacher.sample_level()
    assert seed == 4242 and not teacher.is_replay_level(seed)
    assert teacher.sample_level()[1] != 4242  # one call only
    host = TeacherActor("robust_plr", ECHO_SPACE, seed=0)
    assert host.sample_level(offered_seed=99)[1] == 99
    ray.kill(teacher.handle)


def test_example_connects_to_the_running_cluster(cluster):
    """examples/ray_shared_teacher.py pointed at this cluster by address, as at a remote one."""
    result = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "ray_shared_teacher.py"),
            "--address",
            cluster,
            "--workers",
            "2",
            "--num-envs",
            "2",
            "--steps",
            "100",
            "--rounds",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    lines = result.stdout.splitlines()
    summary = next(line for line in lines if line.startswith("episodes workers="))
    workers, teacher = (int(part.split("=")[1]) for part in summary.split()[1:])
    assert workers == teacher > 0
    state = json.loads(next(line for line in lines if line.startswith("teacher:")).split(":", 1)[1])
    assert state["teacher"] == "curate" and state["episodes"] == teacher
