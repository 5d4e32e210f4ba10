"""One Jupyter kernel for grading, driven cell by cell through nbclient.

:class:`KernelSession` starts a kernel (in its own process; the kernelspec picks the Python),
caps its address space with ``RLIMIT_AS`` before any student code runs, and runs one cell at
a time with a time limit. Every outcome is a :class:`CellOutcome`; nothing here raises for a
student's error, a timeout or a kernel that died.
"""
from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellTimeoutError, DeadKernelError

TIMEOUT_ENAME = "CellTimeout"
SETUP = """\
import resource as _r
_limit = {limit}
_soft, _hard = _r.getrlimit(_r.RLIMIT_AS)
if _hard != _r.RLIM_INFINITY:
    _limit = min(_limit, _hard)
_r.setrlimit(_r.RLIMIT_AS, (_limit, _limit))
del _r, _limit, _soft, _hard
"""


@dataclass(frozen=True)
class CellOutcome:
    """status: "ok", "error" (ename/evalue say which), "timeout" or "dead"."""
    status: str
    ename: str = ""
    evalue: str = ""

    def describe(self) -> str:
        return self.status if self.status != "error" else f"{self.ename}: {self.evalue}"[:300]


class KernelSession:
    """A started kernel; ``run(source, seconds)`` executes one cell. Use as a context manager."""

    def __init__(self, kernel_name: str, cwd: str, memory_mb: int, startup_timeout: int = 60):
        self.nb = nbformat.v4.new_notebook()
        self.client = NotebookClient(
            self.nb, kernel_name=kernel_name, timeout=60, startup_timeout=startup_timeout,
            allow_errors=True, interrupt_on_timeout=True, record_timing=False,
            error_on_timeout={"ename": TIMEOUT_ENAME, "evalue": "the cell ran past its time limit", "traceback": []},
            resources={"metadata": {"path": cwd}})
        self.memory_mb = memory_mb
        self.stack = contextlib.ExitStack()

    def __enter__(self) -> "KernelSession":
        self.stack.enter_context(self.client.setup_kernel())
        outcome = self.run(SETUP.format(limit=int(self.memory_mb) * 2 ** 20), 30)
        if outcome.status != "ok":
            raise RuntimeError(f"could not set the kernel's memory limit: {outcome.describe()}")
        return self

    def __exit__(self, *exc) -> None:
        with contextlib.suppress(Exception):
            self.stack.close()

    @property
    def pid(self) -> "int | None":
        provisioner = getattr(self.client.km, "provisioner", None)
        return getattr(provisioner, "pid", None)

    def run(self, source: str, seconds: float) -> CellOutcome:
        """Execute one cell with a time limit (interrupting the kernel when it runs past)."""
        cell = nbformat.v4.new_code_cell(source)
        self.nb.cells.append(cell)
        self.client.timeout = max(1, math.ceil(seconds))
        start = time.monotonic()
        try:
            self.client.execute_cell(cell, len(self.nb.cells) - 1)
        except DeadKernelError:
            return CellOutcome("dead")
        except CellTimeoutError:
            return CellOutcome("timeout")
        except Exception as exc:  # a reply nbclient cannot digest: treat the kernel as lost
            return CellOutcome("dead", type(exc).__name__, str(exc))
        finally:
            self.nb.cells[-1] = nbformat.v4.new_code_cell("")  # keep no student output around
        for output in cell.get("outputs", []):
            if output.get("output_type") == "error":
                late = time.monotonic() - start >= self.client.timeout - 0.5
                if output.get("ename") == TIMEOUT_ENAME or (late and output.get("ename") == "KeyboardInterrupt"):
                    return CellOutcome("timeout")
                return CellOutcome("error", str(output.get("ename")), str(output.get("evalue")))
        return CellOutcome("ok")

    def responsive(self, seconds: float = 5) -> bool:
        """True if the kernel answers a trivial cell (after an interrupt it may still be busy)."""
        return self.run("pass", seconds).status == "ok"
