"""Start and stop a private JupyterLab server and a headless chromium for the browser test.

Everything is bounded and always cleaned up: the server runs in its own process group, and
on stop the server, its kernels (their process ids are collected from the server's process
tree before it is signalled) and anything they started get SIGTERM, then SIGKILL after a few
seconds. Only processes this module started (and their descendants) are touched.
"""
from __future__ import annotations

import atexit
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get("SCDEPTH_CHROMIUM", "/usr/bin/chromium")
# The flags this machine needs (REFERENCE_FACTS §13): without the background-networking ones,
# chromium keeps trying to reach Google's hosts through a closed network. Playwright adds
# --headless and a fresh temporary --user-data-dir itself (and --no-sandbox when not sandboxed).
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-dev-shm-usage",
]
if os.environ.get("SCDEPTH_BROWSER_WEBGL", "0") not in ("", "0"):
    # WebGL in software (SwiftShader), so the rerun viewer can draw without a GPU
    CHROMIUM_ARGS += ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"]

# JupyterLab user settings for the test's private settings folder: never autosave (the
# committed notebooks must stay output-free), no news/update toasts over the screenshots,
# every cell in the DOM (no virtual scrolling) so outputs can be queried.
LAB_SETTINGS = {
    "@jupyterlab/docmanager-extension/plugin.jupyterlab-settings": {"autosave": False},
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings": {
        "fetchNews": "false", "checkForUpdates": False},
    "@jupyterlab/notebook-extension/tracker.jupyterlab-settings": {"windowingMode": "none"},
}

# The server refuses every save (an HTTPError in a pre-save hook rejects it): whatever the
# page does, the notebooks on disk (the lead's, written by generators) are never touched.
SAVE_REFUSER = '''
from tornado.web import HTTPError

def _refuse_save(model, path, contents_manager, **kwargs):
    raise HTTPError(403, "the browser test's JupyterLab never saves files")

c.FileContentsManager.pre_save_hook = _refuse_save
'''


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _descendants(pid: int) -> list[int]:
    try:
        import psutil
    except ImportError:  # pragma: no cover - psutil comes with ipykernel
        return []
    try:
        return [p.pid for p in psutil.Process(pid).children(recursive=True)]
    except psutil.Error:
        return []


def _signal(pids, sig) -> None:
    for pid in pids:
        try:
            os.kill(pid, sig)
        except (ProcessLookupError, PermissionError):
            pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie child of ours counts as gone
        done, _ = os.waitpid(pid, os.WNOHANG)
        return done == 0
    except ChildProcessError:
        return True


def kill_tree(proc: subprocess.Popen, grace: float = 10.0) -> None:
    """SIGTERM the process, its group and its descendants; SIGKILL what is left after ``grace`` s."""
    if proc.poll() is not None and not _descendants(proc.pid):
        return
    pids = [proc.pid, *_descendants(proc.pid)]
    try:
        os.killpg(proc.pid, signal.SIGTERM)  # the server was started as a group leader
    except (ProcessLookupError, PermissionError):
        pass
    _signal(pids, signal.SIGTERM)
    deadline = time.monotonic() + grace
    while time.monotonic() < deadline:
        proc.poll()
        if not any(_alive(p) for p in pids):
            return
        time.sleep(0.2)
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    _signal(pids, signal.SIGKILL)
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:  # pragma: no cover
        pass


@dataclass
class Lab:
    """A running ``jupyter lab`` on 127.0.0.1 with a random token."""

    port: int
    token: str
    proc: subprocess.Popen
    log_path: Path
    tmp: Path
    _log: object = field(repr=False, default=None)

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def url(self, path: str) -> str:
        sep = "&" if "?" in path else "?"
        return f"{self.base}{path}{sep}token={self.token}"

    def api(self, path: str, method: str = "GET", timeout: float = 10.0):
        req = urllib.request.Request(f"{self.base}{path}", method=method,
                                     headers={"Authorization": f"token {self.token}"})
        with urllib.request.urlopen(req, timeout=timeout) as r:
            body = r.read()
        return json.loads(body) if body else None

    def log_tail(self, n: int = 40) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return "(no log)"

    def shutdown_kernels(self) -> None:
        """Stop every kernel of this server (each chapter gets a fresh one; 2 cores only)."""
        try:
            for k in self.api("/api/kernels"):
                try:
                    self.api(f"/api/kernels/{k['id']}", method="DELETE", timeout=30)
                except (urllib.error.URLError, OSError):
                    pass
        except (urllib.error.URLError, OSError, ValueError):
            pass

    def stop(self) -> None:
        if self in _RUNNING:
            _RUNNING.remove(self)
        if self.proc.poll() is None:
            self.shutdown_kernels()
        kill_tree(self.proc)
        if self._log is not None:
            self._log.close()
        shutil.rmtree(self.tmp, ignore_errors=True)


_RUNNING: list[Lab] = []


@atexit.register
def _stop_all() -> None:
    """Last resort (an interrupted pytest may skip its finalizers): stop what is still running."""
    for lab in list(_RUNNING):
        lab.stop()


def start_lab(log_path: Path, env_extra: dict[str, str], startup_timeout: float = 90.0) -> Lab:
    """``jupyter lab`` from this venv, serving the repository root; waits until it answers."""
    jupyter = Path(sys.executable).parent / "jupyter"
    if not jupyter.exists():
        raise RuntimeError(f"{jupyter} not found: run `make setup` (JupyterLab comes with requirements.txt)")
    tmp = Path(tempfile.mkdtemp(prefix="scdepth-lab-"))
    settings = tmp / "settings"
    for rel, value in LAB_SETTINGS.items():
        p = settings / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(value))
    (tmp / "workspaces").mkdir()
    config = tmp / "jupyter_server_config.py"
    config.write_text(SAVE_REFUSER)
    port, token = free_port(), secrets.token_hex(16)
    env = dict(os.environ, **env_extra, JUPYTERLAB_SETTINGS_DIR=str(settings),
               JUPYTERLAB_WORKSPACES_DIR=str(tmp / "workspaces"), JUPYTER_RUNTIME_DIR=str(tmp / "runtime"))
    env.pop("MPLBACKEND", None)  # the kernels' inline backend must draw the figures
    cmd = [str(jupyter), "lab", "--no-browser", "--ServerApp.ip=127.0.0.1", f"--port={port}",
           "--ServerApp.port_retries=0", f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={ROOT}",
           "--ServerApp.terminals_enabled=False", f"--config={config}"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:  # CI and this machine run as root
        cmd.append("--allow-root")
    log_path.parent.mkdir(parents=True, exist_ok=True)
    log = open(log_path, "w")
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    lab = Lab(port, token, proc, log_path, tmp, log)
    _RUNNING.append(lab)
    deadline = time.monotonic() + startup_timeout
    try:
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"jupyter lab exited with code {proc.returncode} while starting; "
                                   f"its log ({log_path}):\n{lab.log_tail()}")
            try:
                lab.api("/api/status", timeout=2)
                return lab
            except (urllib.error.URLError, OSError, ValueError):
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"jupyter lab did not answer on port {port} within {startup_timeout:.0f} s; "
                                   f"its log ({log_path}):\n{lab.log_tail()}")
            time.sleep(0.5)
    except BaseException:
        lab.stop()
        raise


def check_chromium() -> str:
    """The chromium binary, or a clear error saying how to get one."""
    path = Path(CHROMIUM)
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise RuntimeError(
            f"chromium not found at {path}. `make test-browser` installs Debian's package "
            "(apt-get install -y chromium, as root); install it yourself with "
            "`sudo apt-get update && sudo apt-get install -y chromium`, or point SCDEPTH_CHROMIUM "
            "at another chromium binary. Never run `playwright install` here.")
    return str(path)
