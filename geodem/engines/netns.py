"""A private network namespace for ``mpirun``, so that its listeners reach no network.

Open MPI 4.1's ``mpirun`` (Debian 12: 4.1.4 with PMIx 4.2.2) always opens its PMIx
server's TCP listener on the wildcard address (``0.0.0.0`` and ``[::]``), whatever
``ptl_*_if_include`` says: PMIx skipped loopback devices for TCP until openpmix pull
request #3718 (2025), and Open MPI issue #14441 reports the same wildcard listener for
local-only jobs in 5.0.10. geodem's ranks talk through shared memory (``btl =
self,vader``) and all live on this machine, so nothing of a run needs a network: ``mpirun``
runs in a new user and network namespace (``unshare -rn``, unprivileged where the kernel
allows user namespaces), whose only interface is its own loopback. Its listeners are then
unreachable from any other host and from this host's other processes.

Where the kernel refuses unprivileged user namespaces, the caller falls back to a plain
``mpirun`` and says so (see :func:`fallback_warning`).
"""
import functools
import shutil
import subprocess
import sys

#: Brings the namespace's loopback up (a new namespace starts with ``lo`` down, and Open
#: MPI's out-of-band channel needs one interface) and execs the launcher. ``ip`` may be
#: missing, so this is a few lines of ioctl (SIOCGIFFLAGS, SIOCSIFFLAGS; IFF_UP = 1).
_LOOPBACK_UP = (
    "import fcntl, os, socket, struct, sys\n"
    "s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)\n"
    "req = struct.pack('16sH22x', b'lo', 0)\n"
    "flags = struct.unpack('16sH22x', fcntl.ioctl(s, 0x8913, req))[1]\n"
    "fcntl.ioctl(s, 0x8914, struct.pack('16sH22x', b'lo', flags | 1))\n"
    "s.close()\n"
    "os.execv(sys.argv[1], sys.argv[1:])\n"
)

#: Inside the namespace the user is mapped to root, which mpirun refuses without these.
NAMESPACE_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}


@functools.lru_cache(maxsize=1)
def available():
    """Whether ``unshare -rn`` works here (probed once per process)."""
    unshare = shutil.which("unshare")
    if unshare is None:
        return False
    try:
        done = subprocess.run([unshare, "-rn", sys.executable, "-c", _LOOPBACK_UP, "/bin/true"],
                              capture_output=True, timeout=20)
    except (OSError, subprocess.SubprocessError):
        return False
    return done.returncode == 0


def isolated(argv):
    """``argv`` run inside a new user and network namespace with its loopback up."""
    return [shutil.which("unshare"), "-rn", sys.executable, "-c", _LOOPBACK_UP] + list(argv)


def fallback_warning():
    """What a user is told where the namespace is not available."""
    return ("mpirun runs without a private network namespace (`unshare -rn` is refused "
            "here: unprivileged user namespaces are off), so its PMIx server listens on "
            "every interface for the run's length (Open MPI 4.1 cannot bind it to loopback); "
            "run --mpi behind a firewall, or allow user namespaces "
            "(sysctl kernel.unprivileged_userns_clone=1)")
