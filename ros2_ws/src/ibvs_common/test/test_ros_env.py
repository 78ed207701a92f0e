"""The product's ROS environment: forced for launched processes, defaults-only for hand-started nodes."""
import os
import subprocess
import sys

import pytest

from ibvs_common import ros_env
from ibvs_common.ros_env import apply_ros_environment, fastdds_profile_path, main, ros_environment


def test_launched_processes_get_localhost_discovery_and_the_profile():
    env = ros_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "PATH": "/bin"}, domain_id=17,
                          log_dir="/tmp/x")
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["ROS_DOMAIN_ID"] == "17" and env["ROS_LOG_DIR"] == "/tmp/x" and env["PATH"] == "/bin"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(fastdds_profile_path())
    assert "<segment_size>16777216</segment_size>" in fastdds_profile_path().read_text()
    assert "<address>127.0.0.1</address>" in fastdds_profile_path().read_text()


def test_fresh_domain_ids_are_valid(monkeypatch):
    monkeypatch.setattr(ros_env, "hold_domain", lambda domain: None)
    ids = {int(ros_environment({})["ROS_DOMAIN_ID"]) for _ in range(50)}
    assert all(1 <= i <= 101 for i in ids) and len(ids) > 1


def test_hand_started_node_keeps_what_its_user_set():
    environ = {"ROS_DOMAIN_ID": "5", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    apply_ros_environment(environ)
    assert environ["ROS_DOMAIN_ID"] == "5" and environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(fastdds_profile_path())
    empty = {}
    apply_ros_environment(empty)
    assert empty["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and empty["ROS_DOMAIN_ID"] == "0"


def test_shell_exports(capsys):
    assert main(["--domain-id", "9", "--log-dir", "/tmp/l"]) == 0
    out = capsys.readouterr().out
    assert "export ROS_DOMAIN_ID='9'" in out and "export ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'" in out


@pytest.mark.ros
def test_a_domain_with_a_participant_is_in_use_and_a_fresh_pick_avoids_it(probe):
    from ibvs_common.ros_env import MAX_DOMAIN_ID, domain_in_use, pick_domain_id

    taken = int(os.environ["ROS_DOMAIN_ID"])
    assert domain_in_use(taken), "the probe node's own domain"
    free = [d for d in range(1, MAX_DOMAIN_ID + 1) if not domain_in_use(d)]
    assert free, "some domain is free"
    assert all(pick_domain_id() != taken for _ in range(20))


def test_each_test_worker_gets_its_own_domain_next_to_the_runs(monkeypatch):
    import ibvs_testing

    monkeypatch.setattr(ibvs_testing, "domain_free", lambda domain: domain != 42)
    run = {"ROS_DOMAIN_ID": "40", "PYTEST_XDIST_WORKER_COUNT": "2"}
    assert ibvs_testing.worker_domain_id(run) is None, "without xdist: the run's domain"
    assert ibvs_testing.worker_domain_id({**run, "PYTEST_XDIST_WORKER": "gw0"}) == 41
    assert ibvs_testing.worker_domain_id({**run, "PYTEST_XDIST_WORKER": "gw1"}) == 44, "42 is in use"
    wrapped = {"ROS_DOMAIN_ID": "101", "PYTEST_XDIST_WORKER_COUNT": "2"}
    assert [ibvs_testing.worker_domain_id({**wrapped, "PYTEST_XDIST_WORKER": w}) for w in ("gw0", "gw1")] == [1, 2]
    assert ibvs_testing.worker_domain_id({**run, "PYTEST_XDIST_WORKER": "gw1", "IBVS_TEST_DOMAIN_ID": "7"}) == 7


def test_a_domain_held_by_a_live_run_is_skipped_by_a_fresh_pick_and_freed_when_it_ends(monkeypatch):
    free = next(d for d in range(200, 232) if not ros_env.domain_held(d))
    probed = next(d for d in range(free + 1, 233) if not ros_env.domain_lock_path(d).exists())
    assert not ros_env.domain_held(probed) and not ros_env.domain_lock_path(probed).exists(), "a probe makes no file"
    holder = subprocess.Popen([sys.executable, "-c", f"from ibvs_common.ros_env import hold_domain\nimport sys, time\n"
                               f"hold_domain({free}); print('held', flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        assert ros_env.domain_held(free), "held by the other process"

        class Draws:
            def __init__(self, seed):
                self.values = iter([free, free - 1])

            def randint(self, low, high):
                return next(self.values, free - 1)

        monkeypatch.setattr(ros_env.random, "Random", Draws)
        monkeypatch.setattr(ros_env, "domain_in_use", lambda domain: False)
        assert ros_env.pick_domain_id() == free - 1, "the held domain is skipped"
    finally:
        holder.kill()
        holder.wait()
    assert not ros_env.domain_held(free), "the kernel dropped the lock with the process"
    ros_environment({}, domain_id=free)
    assert ros_env.domain_held(free), "setting up a run's environment holds its domain"
