"""An evaluation command that ends without interpreter teardown still delivers all its output and its status."""

import subprocess
import sys

COMMAND = """
import atexit, logging, sys
from lerobot_slotmpc.evaluation.command_exit import run_then_exit
logging.basicConfig(stream=sys.stderr, level=logging.INFO, force=True)
atexit.register(lambda: print("teardown ran"))
def main():
    if "--fail" in sys.argv:
        raise ValueError("bad input")
    print("x" * 200_000, end="")  # more than a pipe's buffer, so a lost flush would show
    logging.info("logged")
run_then_exit(main)
"""


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", COMMAND, *args], capture_output=True, text=True, timeout=120)


def test_output_is_flushed_and_teardown_skipped():
    done = run()
    assert done.returncode == 0, done.stderr
    assert done.stdout == "x" * 200_000  # flushed, and the atexit hook (teardown) never ran
    assert "logged" in done.stderr


def test_a_failing_command_still_fails_with_its_traceback():
    failed = run("--fail")
    assert failed.returncode == 1
    assert "ValueError: bad input" in failed.stderr
    assert "teardown ran" in failed.stdout
