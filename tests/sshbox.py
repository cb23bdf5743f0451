"""A throw-away OpenSSH server on 127.0.0.1 for running programs through a real SSH session.

`SSHServer` generates its own host and user keys, ``authorized_keys``, ``sshd_config`` and
``known_hosts`` in a temporary directory and runs ``/usr/sbin/sshd -D`` as a child process on
a free loopback port.  Nothing outside that directory is touched except ``/run/sshd`` (sshd's
compiled-in privilege-separation directory, created if missing).  The ssh client is run with
``-F /dev/null`` and explicit options, so neither ``/etc/ssh`` nor ``~/.ssh`` is consulted.

`SSHServer.session` starts ``ssh -tt`` on a local pseudo-terminal and returns a
`ptyterm.TermSession`, whose pyte screen then shows exactly what the remote program's output
looks like after it went through sshd, the network and the ssh client.
"""

from __future__ import annotations

import getpass
import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path

import pytest

from ptyterm import TermSession, child_env

HOST = "127.0.0.1"
#: Variables the server accepts from the client (``AcceptEnv``); others sent are dropped.
ACCEPT_ENV = ("TERM", "COLORTERM", "NO_COLOR", "FORCE_COLOR", "LANG", "LC_*", "TERMPHONG_*",
              "TEXTUAL_*")
#: How `sshd_path` looks for the daemon.
SSHD_CANDIDATES = ("/usr/sbin/sshd", "/usr/local/sbin/sshd", "/sbin/sshd")
INSTALL_HINT = ("DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "
                "openssh-server openssh-client")


def sshd_path() -> str | None:
    """Absolute path of sshd (sshd refuses to run from a relative path), or None."""
    for candidate in SSHD_CANDIDATES:
        if os.access(candidate, os.X_OK):
            return candidate
    found = shutil.which("sshd")
    return os.path.abspath(found) if found else None


def missing_tools() -> list[str]:
    """Names of the OpenSSH programs the harness needs but cannot find."""
    missing = [] if sshd_path() else ["sshd"]
    return missing + [tool for tool in ("ssh", "ssh-keygen") if not shutil.which(tool)]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind((HOST, 0))
        return sock.getsockname()[1]


def remote_command(argv: Sequence[str] | str, cwd: str | os.PathLike[str] | None = None,
                   path: str | None = None, pythonpath: str | None = None) -> str:
    """The line sshd's login shell runs: ``export PATH=..``, optional ``cd``, then *argv*.

    PATH is exported here because the remote login shell may rewrite it (``~/.bashrc`` is
    sourced for ssh commands on Debian).  PYTHONPATH too, when the tests run with one: the
    remote ``python -m termphong`` must import the checkout under test, not an installed copy.
    An argv list is quoted and ``exec``'d.
    """
    parts = [f"export PATH={shlex.quote(path)}"] if path else []
    if pythonpath:
        parts.append(f"export PYTHONPATH={shlex.quote(pythonpath)}")
    if cwd is not None:
        parts.append(f"cd {shlex.quote(str(cwd))}")
    parts.append(argv if isinstance(argv, str) else "exec " + shlex.join(argv))
    return " && ".join(parts)


class SSHServer:
    """sshd on 127.0.0.1:<free port>, accepting only a generated key for the current user.

    Use as a context manager (or `start`/`stop`).  Remote commands get the harness's own
    ``PATH`` with ``sys.executable``'s directory first (``SetEnv`` in sshd_config and an
    ``export`` in front of the command), so ``python``/``termphong`` resolve to the same
    interpreter and entry point as the tests.
    """

    def __init__(self, workdir: str | os.PathLike[str] | None = None,
                 accept_env: Sequence[str] = ACCEPT_ENV, log_level: str = "VERBOSE") -> None:
        sshd = sshd_path()
        if sshd is None or missing_tools():
            raise FileNotFoundError(f"OpenSSH missing ({missing_tools()}); install: {INSTALL_HINT}")
        self.sshd = sshd
        self._own_dir = workdir is None
        self.dir = Path(tempfile.mkdtemp(prefix="sshbox-") if workdir is None else workdir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.accept_env = tuple(accept_env)
        self.log_level = log_level
        self.user = getpass.getuser()
        self.host = HOST
        self.port = 0
        self.key = self.dir / "id_ed25519"
        self.host_key = self.dir / "ssh_host_ed25519_key"
        self.config = self.dir / "sshd_config"
        self.known_hosts = self.dir / "known_hosts"
        self.log_path = self.dir / "sshd.log"
        self.remote_path = os.pathsep.join(
            dict.fromkeys([os.path.dirname(sys.executable), *os.environ["PATH"].split(":")]))
        self.proc: subprocess.Popen[bytes] | None = None
        self._sessions: list[TermSession] = []

    # -- lifecycle -------------------------------------------------------------------------

    def start(self, timeout: float = 10.0) -> SSHServer:
        """Generate keys and config, start sshd and wait until it greets on its port."""
        self._keygen(self.host_key)
        self._keygen(self.key)
        (self.dir / "authorized_keys").write_text(self.key.with_suffix(".pub").read_text())
        host_pub = self.host_key.with_suffix(".pub").read_text().split()
        if os.geteuid() == 0:
            Path("/run/sshd").mkdir(mode=0o755, exist_ok=True)
        for _attempt in range(3):  # the free port can be grabbed between probe and bind
            self.port = _free_port()
            self.known_hosts.write_text(f"[{HOST}]:{self.port} {host_pub[0]} {host_pub[1]}\n")
            self.config.write_text(self._sshd_config())
            with open(self.log_path, "ab") as log:  # early errors land on stderr
                self.proc = subprocess.Popen(
                    [self.sshd, "-D", "-f", str(self.config), "-E", str(self.log_path)],
                    stdin=subprocess.DEVNULL, stdout=log, stderr=log, start_new_session=True,
                )
            if self._wait_ready(timeout):
                return self
            self._kill()
        raise RuntimeError(f"sshd did not start; log:\n{self.log()}")

    def _keygen(self, path: Path) -> None:
        if not path.exists():
            subprocess.run(["ssh-keygen", "-q", "-t", "ed25519", "-N", "", "-C", "sshbox",
                            "-f", str(path)], check=True, stdin=subprocess.DEVNULL)

    def _sshd_config(self) -> str:
        d = self.dir
        lines = [
            f"ListenAddress {HOST}:{self.port}",
            f"HostKey {self.host_key}",
            f"PidFile {d / 'sshd.pid'}",
            f"AuthorizedKeysFile {d / 'authorized_keys'}",
            f"AllowUsers {self.user}",
            "PermitRootLogin prohibit-password",
            "PubkeyAuthentication yes",
            "PasswordAuthentication no",
            "KbdInteractiveAuthentication no",
            "UsePAM no",
            "StrictModes no",
            "PermitUserEnvironment no",
            "PermitUserRC no",
            "UseDNS no",
            "PrintMotd no",
            "PrintLastLog no",
            "X11Forwarding no",
            "AllowTcpForwarding no",
            "AllowAgentForwarding no",
            "PermitTTY yes",
            "ClientAliveInterval 0",
            f"LogLevel {self.log_level}",
            f"AcceptEnv {' '.join(self.accept_env)}",
            f"SetEnv PATH={self.remote_path}",
        ]
        return "\n".join(lines) + "\n"

    def _wait_ready(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            assert self.proc is not None
            if self.proc.poll() is not None:
                return False
            try:
                with socket.create_connection((HOST, self.port), timeout=1.0) as sock:
                    if sock.recv(8).startswith(b"SSH-2.0"):
                        return True
            except OSError:
                time.sleep(0.02)
        return False

    def _kill(self) -> None:
        if self.proc is None:
            return
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:  # the group holds the listener and every per-connection sshd
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(3)
                break
            except subprocess.TimeoutExpired:
                continue

    def stop(self) -> None:
        """Close all sessions, stop sshd and its connection processes, remove the temp dir."""
        for session in self._sessions:
            session.close()
        self._sessions.clear()
        self._kill()
        self.proc = None
        if self._own_dir:
            shutil.rmtree(self.dir, ignore_errors=True)

    def __enter__(self) -> SSHServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def log(self) -> str:
        """sshd's log so far (useful in assertion messages)."""
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    # -- clients ---------------------------------------------------------------------------

    def ssh_argv(self, command: Sequence[str] | str, send_env: Sequence[str] = (),
                 tty: bool = True, cwd: str | os.PathLike[str] | None = None) -> list[str]:
        """Full ``ssh`` client command line for running *command* remotely."""
        opts = {
            "BatchMode": "yes", "IdentitiesOnly": "yes", "IdentityAgent": "none",
            "UserKnownHostsFile": str(self.known_hosts), "GlobalKnownHostsFile": "/dev/null",
            "StrictHostKeyChecking": "yes", "UpdateHostKeys": "no",
            "ControlMaster": "no", "ControlPath": "none", "ForwardAgent": "no",
            "ForwardX11": "no", "LogLevel": "ERROR", "ConnectTimeout": "10",
        }
        argv = ["ssh", "-F", "/dev/null", "-e", "none", "-i", str(self.key),
                "-p", str(self.port), "-l", self.user]
        argv += ["-tt"] if tty else ["-T"]
        for key, value in opts.items():
            argv += ["-o", f"{key}={value}"]
        for name in send_env:
            argv += ["-o", f"SendEnv={name}"]
        return [*argv, HOST, remote_command(command, cwd, self.remote_path,
                                            os.environ.get("PYTHONPATH"))]

    def session(self, command: Sequence[str] | str, cols: int = 80, rows: int = 24,
                env: Mapping[str, str] | None = None, term: str = "xterm-256color",
                cwd: str | os.PathLike[str] | None = None,
                session_class: type[TermSession] = TermSession) -> TermSession:
        """Run *command* remotely on a *cols* x *rows* terminal; returns the live session.

        *command* is an argv list (quoted and ``exec``'d by the remote shell) or a shell
        string.  *term* travels in the pty request; *env* (and LANG) is put in the ssh client's
        environment and sent with ``SendEnv`` (only names matching ``accept_env`` arrive).
        """
        env = dict(env or {})
        local_env = child_env(env, term)
        argv = self.ssh_argv(command, send_env=sorted({*env, "LANG"}), cwd=cwd)
        session = session_class(argv, cols, rows, local_env)
        self._sessions.append(session)
        return session

    def run(self, command: Sequence[str] | str, timeout: float = 30.0,
            env: Mapping[str, str] | None = None) -> subprocess.CompletedProcess[str]:
        """Run *command* remotely without a tty and capture its output."""
        env = dict(env or {})
        return subprocess.run(self.ssh_argv(command, send_env=sorted(env), tty=False),
                              env=child_env(env), capture_output=True, text=True,
                              timeout=timeout, stdin=subprocess.DEVNULL)


def skip_reason() -> str | None:
    """Why SSH tests cannot run here, or None when they can."""
    missing = missing_tools()
    return f"OpenSSH not installed ({', '.join(missing)}): {INSTALL_HINT}" if missing else None


def ssh_server_fixture(scope: str = "module") -> Callable[..., Iterator[SSHServer]]:
    """Make a pytest fixture yielding a running `SSHServer`; skips if OpenSSH is missing.

    In a test module: ``ssh_server = ssh_server_fixture()``.
    """

    @pytest.fixture(scope=scope)  # type: ignore[call-overload]
    def ssh_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SSHServer]:
        reason = skip_reason()
        if reason:
            pytest.skip(reason)
        with SSHServer(tmp_path_factory.mktemp("sshd")) as server:
            yield server

    return ssh_server
