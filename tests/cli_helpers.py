"""The one way the tests run the command line: ``python -m rollmpc ARGS`` in a subprocess."""
import subprocess
import sys


def run_cli(*args, timeout=600, cwd=None) -> subprocess.CompletedProcess:
    """Runs ``rollmpc ARGS`` (each argument str()-ed), capturing stdout and stderr as text."""
    return subprocess.run([sys.executable, "-m", "rollmpc", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)
