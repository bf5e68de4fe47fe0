"""A warm server for `whitted render` (and check, ir, fmt, pov): start-up paid once.

A render's fixed cost is start-up, not tracing: the interpreter, numpy, Numba and its typing
and lowering registries, lark and OpenImageIO take about 0.75 s of the 0.9 s a tiny scene
needs, every run. The first `whitted render` runs in its own process as always and then
starts a server that does those imports once and waits. Each later render connects to it
(a Unix socket), hands over its standard input, output and error, working folder, umask and
environment, and the server forks: the child is a fresh process in every respect that
matters (it has done nothing but import modules, as any whitted process does first; no
render state exists before the fork), so it runs the command exactly as the process that
asked would, with that process's files and terminal, and dies. The asking process forwards
the signals it gets (Ctrl-C, SIGTERM, SIGHUP) to the child and exits with the child's
status, so to a shell, a script or a terminal nothing differs but the time.

What makes a server answer only the processes it is right for: its name (an abstract Unix
socket, so no file is left behind) is a hash of the Python executable, of every source file
of `lang` and `renderer` (path, size, modification time) and of the library packages they
import, of the environment variables read when modules load (NUMBA_*, WHITTED_*, PYTHON*,
the locale, HOME), and of what a child inherits from the server instead of the asking
process (resource limits, priority, processor affinity, groups). Editing a file, upgrading
Numba or changing NUMBA_CACHE_DIR gives another name, so a new server; an old one exits
when it sees its files changed (it looks every few seconds) or after `IDLE_S` seconds
without a request. Both ends check that the other runs as the same user. `WHITTED_SERVER=0`
turns it off (the test suite does, but for the tests of this module). Linux only (abstract
sockets, fd passing); elsewhere every run is in-process. Kernels are not held by the
server: each child loads its scene's kernel from the kernel cache as a process does
(0.02 s).

Commands served: those in `SERVED` (not `povray`, `compare`, `golden` or `watch`, which
run other programs or run long), whose module has a `warm()` that imports what the command
needs. The language half imports no renderer module here either; the server
imports the plugin by name, as lang/cli.py does.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import socket
import struct
import sys

# Commands a server runs, and the module whose warm() loads what each needs.
SERVED = {"render": "renderer.cli", "check": "lang.cli", "ir": "lang.cli", "fmt": "lang.cli",
          "pov": "lang.pov_cli"}
# A server with nothing to do for this long exits (WHITTED_SERVER_IDLE overrides, seconds).
IDLE_S = 900.0
# How often an idle server looks whether its files changed (then it exits at once, so that
# editing the sources does not leave a server per edit waiting out IDLE_S).
_RECHECK_S = 5.0
# Environment variables that modules read when they load, so a server loaded under other
# values would behave differently: a different value means a different server.
_KEY_PREFIXES = ("NUMBA_", "WHITTED_", "PYTHON", "OPENBLAS_", "OMP_", "MKL_", "OIIO",
                 "OPENIMAGEIO", "LC_", "LD_")
_KEY_NAMES = ("LANG", "LANGUAGE", "HOME", "XDG_CACHE_HOME", "TMPDIR")
_LIMITS = ("RLIMIT_AS", "RLIMIT_DATA", "RLIMIT_RSS", "RLIMIT_CPU", "RLIMIT_FSIZE",
           "RLIMIT_NOFILE", "RLIMIT_STACK", "RLIMIT_CORE", "RLIMIT_NPROC")
_LIBRARIES = ("numpy", "numba", "llvmlite", "lark", "OpenImageIO")
_MAX_REQUEST = 1 << 24  # bytes of a request (argv, cwd and environment as JSON)
_LEN = struct.Struct("!I")
SERVING = False  # True in a server's child: `--stats` says the run was served


def enabled(env=os.environ) -> bool:
    return (sys.platform.startswith("linux")
            and env.get("WHITTED_SERVER", "1").lower() not in ("0", "", "no", "off"))


def _sources() -> list[str]:
    """The folders of `lang` and `renderer` as this process would import them."""
    here = os.path.dirname(os.path.abspath(__file__))
    return [here, os.path.join(os.path.dirname(here), "renderer")]


def server_key() -> str:
    """The name of the server that may run this process's commands (see the module text):
    of this process's environment, limits and files."""
    import resource
    h = hashlib.sha256()
    h.update(f"{sys.executable}\0{sys.version}\0{os.getuid()}\0{os.getgroups()}\0".encode())
    # What a child inherits from the server rather than from the asking process: its limits,
    # priority and processors (`nice whitted render`, `taskset`, `ulimit -v` are kept).
    limits = [resource.getrlimit(getattr(resource, name)) for name in _LIMITS]
    h.update(f"{limits}\0{os.getpriority(os.PRIO_PROCESS, 0)}\0"
             f"{sorted(os.sched_getaffinity(0))}\0".encode())
    for name in sorted(os.environ):
        if name in ("WHITTED_SERVER", "WHITTED_SERVER_IDLE"):
            continue  # the server's own switches: they change nothing it loads
        if name.startswith(_KEY_PREFIXES) or name in _KEY_NAMES:
            h.update(f"{name}={os.environ[name]}\0".encode())
    for folder in _sources():
        for root, dirs, files in os.walk(folder):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            for f in sorted(files):
                if f.endswith((".py", ".lark")):
                    _stat_into(h, os.path.join(root, f))
    import importlib.util
    for lib in _LIBRARIES:
        spec = importlib.util.find_spec(lib)
        if spec is not None and spec.origin:
            _stat_into(h, spec.origin)
    return h.hexdigest()[:32]


def _stat_into(h, path: str) -> None:
    try:
        st = os.stat(path)
    except OSError:
        return
    h.update(f"{path}\0{st.st_size}\0{st.st_mtime_ns}\0".encode())


def _address(key: str) -> bytes:
    return f"\0whitted-{os.getuid()}-{key}".encode()


def _peer(sock: socket.socket) -> tuple[int, int, int]:
    """(pid, uid, gid) of the process at the other end."""
    creds = sock.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, struct.calcsize("3i"))
    return struct.unpack("3i", creds)


def _same_user(sock: socket.socket) -> bool:
    return _peer(sock)[1] == os.getuid()


def server_pid() -> int | None:
    """The process id of the server this process would use, or None where none listens."""
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
            sock.connect(_address(server_key()))
            sock.sendall(_LEN.pack(0))  # not a request: the server drops it at once
            return _peer(sock)[0]
    except OSError:
        return None


def _send(sock: socket.socket, message: dict) -> None:
    sock.sendall((json.dumps(message) + "\n").encode())


def _lines(sock: socket.socket):
    """The JSON messages the other end sends, one a line, until it closes."""
    buf = b""
    while True:
        try:
            chunk = sock.recv(4096)
        except OSError:
            return
        if not chunk:
            return
        buf += chunk
        while b"\n" in buf:
            line, buf = buf.split(b"\n", 1)
            yield json.loads(line)


# ---------------------------------------------------------------------------------- client
def run_served(argv: list[str], key: str) -> int | None:
    """Run `whitted ARGV` in the child of the warm server named `key` (server_key()): its
    exit status, or None where no server answered (nothing was run then; the caller runs
    the command itself)."""
    try:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.connect(_address(key))
        if not _same_user(sock):
            sock.close()
            return None
        request = json.dumps({"argv": argv, "argv0": sys.argv[0], "cwd": os.getcwd(),
                              "umask": _umask(), "env": dict(os.environ)}).encode()
        socket.send_fds(sock, [_LEN.pack(len(request)) + request], [0, 1, 2])
    except (OSError, ValueError):  # no server; a closed standard stream; an odd environment
        return None
    messages = _lines(sock)
    first = next(messages, None)
    if not first or "pid" not in first:
        return None  # the server refused or went away before it forked: nothing ran
    pid = first["pid"]

    def forward(signum, frame):
        try:
            os.kill(pid, signum)
        except ProcessLookupError:
            pass

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT):
        signal.signal(sig, forward)
    status = next(messages, None)
    if status is None:
        print("whitted: the warm server went away; the command's outcome is unknown",
              file=sys.stderr)
        return 1
    if "signal" in status:  # the child died of a signal: die of it too, as a shell expects
        signum = status["signal"]
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return 128 + signum
    return status["exit"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def start_server(key: str) -> None:
    """Start the server named `key`, detached, for the runs that follow (it exits at once
    where one is already listening). Nothing waits for it."""
    import subprocess
    parent = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    code = (f"import sys; sys.path.insert(0, {parent!r}); "
            f"from lang.warm import serve; serve({key!r})")
    try:
        subprocess.Popen([sys.executable, "-P", "-c", code], cwd="/",
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True, close_fds=True)
    except OSError:
        pass


# ---------------------------------------------------------------------------------- server
def serve(key: str) -> None:
    """Listen under `key`, load the served commands' modules, then fork a child for each
    request until `IDLE_S` seconds pass with nothing to do."""
    import gc
    import importlib
    import selectors
    import time

    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        listener.bind(_address(key))
    except OSError:
        return  # another server has the name: it serves
    listener.listen(64)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as lang/cli.py, before numpy loads
    for module in dict.fromkeys(SERVED.values()):
        try:
            importlib.import_module(module).warm()
        except ImportError:  # (Numba missing: the language's commands are served still)
            pass
    if server_key() != key:
        return  # this interpreter would load other files than its clients: serve none
    gc.collect()
    gc.freeze()  # children share these pages; a collection would touch (copy) them all
    idle = float(os.environ.get("WHITTED_SERVER_IDLE", IDLE_S))

    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_r, False)
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    signal.signal(signal.SIGCHLD, lambda signum, frame: None)
    sel = selectors.DefaultSelector()
    sel.register(listener, selectors.EVENT_READ)
    sel.register(wake_r, selectors.EVENT_READ)
    children: dict[int, socket.socket] = {}
    last = time.monotonic()
    while True:
        left = max(0.0, last + idle - time.monotonic())
        timeout = None if children else min(_RECHECK_S, left)
        events = sel.select(timeout)
        if not events and not children:
            if time.monotonic() - last >= idle or server_key() != key:
                return  # idle, or its files were edited: a new server serves them
        for sk, _ in events:
            if sk.fileobj is listener:
                last = time.monotonic()
                _accept(listener, sel, children, (listener, wake_r, wake_w))
            elif sk.fileobj == wake_r:
                try:
                    os.read(wake_r, 4096)
                except BlockingIOError:
                    pass
            else:  # a client closed its end before its child ended: stop the child
                conn = sk.fileobj
                sel.unregister(conn)
                for pid, c in children.items():
                    if c is conn:
                        _kill(pid, signal.SIGTERM)
        if _reap(sel, children) and not children:
            last = time.monotonic()


def _kill(pid: int, signum: int) -> None:
    try:
        os.kill(pid, signum)
    except ProcessLookupError:
        pass


def _reap(sel, children: dict) -> bool:
    """Report each ended child's status to its client; whether any ended."""
    ended = False
    while children:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            break
        if pid == 0:
            break
        conn = children.pop(pid, None)
        if conn is None:
            continue
        ended = True
        message = ({"signal": os.WTERMSIG(status)} if os.WIFSIGNALED(status)
                   else {"exit": os.waitstatus_to_exitcode(status)})
        try:
            _send(conn, message)
        except OSError:
            pass
        try:
            sel.unregister(conn)
        except (KeyError, ValueError):
            pass
        conn.close()
    return ended


def _accept(listener, sel, children: dict, own_fds) -> None:
    import selectors
    try:
        conn, _ = listener.accept()
    except OSError:
        return
    fds: list[int] = []
    try:
        if not _same_user(conn):
            conn.close()
            return
        conn.settimeout(2.0)  # a client sends its request as it connects; else dropped
        head, fds, _flags, _addr = socket.recv_fds(conn, 65536, 3)
        if len(head) < _LEN.size or len(fds) != 3:
            raise OSError("a malformed request")
        size = _LEN.unpack(head[:_LEN.size])[0]
        if size > _MAX_REQUEST:
            raise OSError("an oversized request")
        body = head[_LEN.size:]
        while len(body) < size:
            chunk = conn.recv(min(1 << 20, size - len(body)))
            if not chunk:
                raise OSError("a truncated request")
            body += chunk
        request = json.loads(body)
        conn.settimeout(None)
    except (OSError, ValueError):
        for fd in fds:
            os.close(fd)
        conn.close()
        return
    pid = os.fork()
    if pid == 0:
        code = 70  # EX_SOFTWARE: only if the child's own handling failed
        try:
            others = [c.fileno() for c in children.values()] + [conn.fileno()]
            code = _child(request, fds, list(own_fds) + others)
        finally:
            os._exit(code)
    for fd in fds:
        os.close(fd)
    children[pid] = conn
    try:
        _send(conn, {"pid": pid})
        sel.register(conn, selectors.EVENT_READ)
    except (OSError, ValueError):
        _kill(pid, signal.SIGTERM)


def _child(request: dict, fds: list[int], close: list) -> int:
    """In the forked child: become the asking process, run its command, flush."""
    signal.set_wakeup_fd(-1)
    for sig in (signal.SIGCHLD, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT):
        signal.signal(sig, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    for f in close:
        try:
            os.close(f if isinstance(f, int) else f.fileno())
        except OSError:
            pass
    for target, fd in enumerate(fds):
        os.dup2(fd, target)
        os.close(fd)
    os.chdir(request["cwd"])
    os.umask(request["umask"])
    os.environ.clear()
    os.environ.update(request["env"])
    sys.argv = [request["argv0"]] + list(request["argv"])
    _fresh_stdio()
    global SERVING
    SERVING = True
    from lang.cli import _main
    try:
        code, _fast = _main(request["argv"])
    except SystemExit as e:  # argparse's usage errors and --help
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        if e.code is not None and not isinstance(e.code, int):
            print(e.code, file=sys.stderr)
    except BaseException:  # what an uncaught exception prints in any process
        import traceback
        traceback.print_exc()
        code = 1
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    return code


def _fresh_stdio() -> None:
    """Standard streams as the interpreter makes them for these files (the server's were
    /dev/null: block-buffered, no terminal)."""
    enc, errors = sys.stdout.encoding, sys.stdout.errors
    sys.stdin = open(0, "r", closefd=False, encoding=sys.stdin.encoding)
    sys.stdout = open(1, "w", buffering=1 if os.isatty(1) else -1, closefd=False,
                      encoding=enc, errors=errors)
    sys.stderr = open(2, "w", buffering=1, closefd=False, encoding=enc,
                      errors="backslashreplace")
