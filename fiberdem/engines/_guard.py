"""The guard of an engine run: ``python -S -I _guard.py FD ARGV...``.

:func:`fiberdem.engines.base.run_limited` starts this script as the leader of a new process group
and keeps the write end of a pipe whose read end is ``FD``. The guard starts ``ARGV`` as its child
(in its process group; the child gets SIGKILL if the guard dies, ``PR_SET_PDEATHSIG``), becomes the
reaper of every orphan below it (``PR_SET_CHILD_SUBREAPER``: an MPI rank whose launcher died stays
its descendant) and waits for whichever comes first:

- the child exits: every descendant it left behind is killed, and the guard exits as the child did
  (the same exit status, or the same signal);
- the pipe reaches its end: the process that started the run died (even by SIGKILL, which it cannot
  catch) or gave up on it, so every descendant and the whole process group are killed (SIGKILL).

Standard library only, and nothing else imported: it starts in a few tens of milliseconds.
"""

import ctypes
import os
import select
import signal
import sys

PR_SET_PDEATHSIG = 1
PR_SET_CHILD_SUBREAPER = 36


def _descendants(pid):
    children = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), ()):
            out.append(c)
            todo.append(c)
    return out


def _kill_below(me):
    for _ in range(3):  # a process forking while it is being killed: look again
        rest = _descendants(me)
        if not rest:
            return
        for p in rest:
            try:
                os.kill(p, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        for p in rest:  # reap what became our zombies (orphans re-parented to us, the subreaper)
            try:
                os.waitpid(p, os.WNOHANG)
            except ChildProcessError:
                pass


def main():
    fd, argv = int(sys.argv[1]), sys.argv[2:]
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
    me = os.getpid()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the starter decides; its Ctrl-C reaches it, not us
    child = os.fork()
    if child == 0:
        try:
            os.close(fd)
            for name in ("SIGINT", "SIGPIPE", "SIGXFSZ"):  # as subprocess restores them: Python ignores these
                if hasattr(signal, name):
                    signal.signal(getattr(signal, name), signal.SIG_DFL)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
            if os.getppid() != me:  # the guard died before the line above
                os._exit(137)
            os.execvp(argv[0], argv)
        except OSError as exc:
            os.write(2, f"cannot run {argv[0]!r}: {exc.strerror or exc}\n".encode())
        os._exit(127)
    try:
        pidfd = os.pidfd_open(child)
    except (AttributeError, OSError):
        pidfd = None
    status = None
    while status is None:
        ready, _, _ = select.select([fd] + ([pidfd] if pidfd is not None else []), [], [],
                                    None if pidfd is not None else 0.05)
        if fd in ready:  # the starter is gone: nothing of this run may outlive it
            _kill_below(me)
            os.killpg(me, signal.SIGKILL)
        pid, st = os.waitpid(child, os.WNOHANG)
        if pid == child:
            status = st
    _kill_below(me)  # strays the engine left behind (an MPI launcher's helpers, ...)
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            import resource

            resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # no core file of ours in the run folder
        except (ImportError, ValueError, OSError):
            pass
        signal.signal(sig, signal.SIG_DFL)
        os.kill(me, sig)
        os._exit(128 + sig)  # a signal whose default is not to terminate
    os._exit(os.WEXITSTATUS(status) if os.WIFEXITED(status) else 1)


if __name__ == "__main__":
    main()
