"""Test-wide settings: headless MuJoCo rendering backend before anything imports mujoco."""

import os
import signal

os.environ.setdefault("MUJOCO_GL", "egl")

# A test run started as a shell's background job (`make test &`) has SIGINT ignored, and every CLI
# process a test starts would inherit that and ignore the Ctrl-C that tests/test_cli_contract.py
# sends. Ctrl-C's default disposition is restored for the run; pytest's own handling is unchanged.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
