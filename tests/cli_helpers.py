"""The ways the tests run the command line: ``python -m rollmpc ARGS`` in a subprocess, waited for
(`run_cli`) or started to be interrupted (`start_cli`)."""
import signal
import subprocess
import sys


def _argv(args) -> list[str]:
    """``python -m rollmpc ARGS`` with this interpreter, each argument str()-ed."""
    return [sys.executable, "-m", "rollmpc", *map(str, args)]


def run_cli(*args, timeout=600, cwd=None) -> subprocess.CompletedProcess:
    """Runs ``rollmpc ARGS`` (each argument str()-ed), capturing stdout and stderr as text."""
    return subprocess.run(_argv(args), capture_output=True, text=True, timeout=timeout, cwd=cwd)


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_cli(*args) -> subprocess.Popen:
    """Starts ``rollmpc ARGS`` without waiting (stdout and stderr piped, as text), for the tests
    that interrupt it. SIGINT is set back to its default in the child first: a test runner
    started in the background by a non-interactive shell (``nohup``, ``&``, some CI runners) has
    SIGINT ignored, a child inherits that, and Python then keeps ignoring it, so the interrupt
    tests would wait out their timeouts instead of testing the interruption."""
    return subprocess.Popen(_argv(args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)
