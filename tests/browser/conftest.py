"""The real-browser tests are collected only by ``make test-browser`` (SCDEPTH_BROWSER_TEST=1).

The default ``make test`` run (pytest over tests/) skips this folder entirely: nothing here is
collected, reported or imported (Playwright is not a runtime dependency).
"""
import os
import signal

if os.environ.get("SCDEPTH_BROWSER_TEST", "") in ("", "0"):
    collect_ignore_glob = ["test_*.py", "browser_lab.py"]
else:
    # `timeout` (the Makefile's outer bound) sends SIGTERM: turn it into an exception so the
    # fixtures' finalizers still stop jupyter, its kernels and chromium.
    def _terminate(signum, _frame):
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, _terminate)
