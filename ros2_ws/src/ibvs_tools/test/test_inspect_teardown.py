"""``ibvs_inspect`` must not hang a terminal in its DDS teardown: past ``TEARDOWN_TIMEOUT_S`` it prints the
stacks and exits. The graph is a stand-in here (no ROS process): only the exit path is under test."""
import subprocess
import sys
import textwrap
import time

HANGING_TEARDOWN = textwrap.dedent("""
    import sys, time
    from ibvs_tools import inspect_cli

    class Node:
        def get_node_names_and_namespaces(self):
            return [("ibvs_controller", "/ibvs"), ("ibvs_inspect_1", "/")]

    class HangingInspector:
        def __init__(self):
            self.node = Node()
        def discover(self):
            pass
        def close(self):
            time.sleep(600)

    inspect_cli.Inspector = HangingInspector
    inspect_cli.TEARDOWN_TIMEOUT_S = 1.0
    sys.exit(inspect_cli.main(["--domain-id", "7", "nodes"]))
""")


def test_a_teardown_that_hangs_ends_with_the_stacks_after_the_result(tmp_path):
    start = time.monotonic()
    result = subprocess.run([sys.executable, "-c", HANGING_TEARDOWN], capture_output=True, text=True, timeout=60,
                            env={"ROS_LOG_DIR": str(tmp_path), "PATH": "/usr/bin:/bin"}, cwd=tmp_path)
    elapsed = time.monotonic() - start
    assert result.stdout.strip() == "/ibvs/ibvs_controller", result.stdout
    assert result.returncode == 1 and "Timeout" in result.stderr and "in close" in result.stderr, result.stderr
    assert elapsed < 30.0, elapsed
