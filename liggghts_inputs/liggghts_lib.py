"""LIGGGHTS through its C library (``libliggghts.so.3``), with ctypes only.

LIGGGHTS-PUBLIC ships no Python wrapper; its ``library.h`` has the LAMMPS
entry points used here (``lammps_open[_no_mpi]``, ``lammps_file``,
``lammps_command``, ``lammps_gather_atoms``, ``lammps_extract_fix``). Under
``mpirun`` the library is opened on ``MPI_COMM_WORLD`` (Open MPI's
``ompi_mpi_comm_world``), with ``MPI_Init`` called here: there is no mpi4py.

``lammps_gather_atoms`` is collective: every rank gets every atom in the
order of the atom IDs, so every rank takes the same decisions from the same
numbers and issues the same commands.
"""
import ctypes
import ctypes.util
import os

import numpy as np

LIBRARY = os.environ.get("GEODEM_LIGGGHTS_LIB", "libliggghts.so.3")
MPI_LIBRARY = os.environ.get("GEODEM_MPI_LIB", "libmpi.so.40")


class LiggghtsError(RuntimeError):
    """The library could not be loaded or opened."""


def unbuffered_stdout():
    """Make the C library's ``stdout`` unbuffered, so that no ERROR line LIGGGHTS prints
    before ``MPI_Abort`` is lost in a buffer (LIGGGHTS' screen is C's stdout)."""
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    stdout = ctypes.c_void_p.in_dll(libc, "stdout")
    libc.setvbuf(stdout, None, 2, 0)        # _IONBF


class Liggghts:
    """One LIGGGHTS instance (``mpi``: on MPI_COMM_WORLD of an ``mpirun`` rank)."""

    def __init__(self, args=(), mpi=False):
        try:
            self.mpi = ctypes.CDLL(MPI_LIBRARY, mode=ctypes.RTLD_GLOBAL) if mpi else None
            self.lib = ctypes.CDLL(LIBRARY, mode=ctypes.RTLD_GLOBAL)
        except OSError as exc:
            raise LiggghtsError(f"cannot load {LIBRARY}: {exc}") from None
        lib = self.lib
        lib.lammps_command.restype = ctypes.c_char_p
        lib.lammps_command.argtypes = [ctypes.c_void_p, ctypes.c_char_p]
        lib.lammps_file.argtypes = [ctypes.c_void_p, ctypes.c_char_p]
        lib.lammps_extract_fix.restype = ctypes.c_void_p
        lib.lammps_extract_fix.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int,
                                           ctypes.c_int, ctypes.c_int, ctypes.c_int]
        lib.lammps_gather_atoms.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int,
                                            ctypes.c_int, ctypes.c_void_p]
        lib.lammps_get_natoms.restype = ctypes.c_int
        lib.lammps_get_natoms.argtypes = [ctypes.c_void_p]
        lib.lammps_free.argtypes = [ctypes.c_void_p]
        lib.lammps_close.argtypes = [ctypes.c_void_p]
        words = [b"liggghts"] + [str(a).encode() for a in args]
        argv = (ctypes.c_char_p * (len(words) + 1))(*words, None)
        self.ptr = ctypes.c_void_p()
        self.rank, self.size = 0, 1
        if mpi:
            self.mpi.MPI_Init(None, None)
            comm = ctypes.c_void_p(ctypes.addressof(
                ctypes.c_char.in_dll(self.mpi, "ompi_mpi_comm_world")))
            r, s = ctypes.c_int(), ctypes.c_int()
            self.mpi.MPI_Comm_rank(comm, ctypes.byref(r))
            self.mpi.MPI_Comm_size(comm, ctypes.byref(s))
            self.rank, self.size = r.value, s.value
            lib.lammps_open.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p,
                                        ctypes.c_void_p]
            lib.lammps_open(len(words), argv, comm, ctypes.byref(self.ptr))
        else:
            lib.lammps_open_no_mpi.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
            lib.lammps_open_no_mpi(len(words), argv, ctypes.byref(self.ptr))
        if not self.ptr.value:
            raise LiggghtsError("lammps_open returned no instance")

    def command(self, text):
        """One input line (LIGGGHTS exits the process on an error in it)."""
        self.lib.lammps_command(self.ptr, text.encode())

    def commands(self, lines):
        for ln in lines:
            self.command(ln)

    def file(self, path):
        self.lib.lammps_file(self.ptr, str(path).encode())

    def natoms(self):
        return int(self.lib.lammps_get_natoms(self.ptr))

    def gather(self, name, count):
        """Per-atom property ``name`` (x, v, f, ...) of every atom, in atom-ID order: (N, count)."""
        n = self.natoms()
        buf = np.zeros(n * count, np.float64)
        self.lib.lammps_gather_atoms(self.ptr, name.encode(), 1, count,
                                     buf.ctypes.data_as(ctypes.c_void_p))
        return buf.reshape(n, count)

    def fix_vector(self, fix_id, count):
        """The first ``count`` entries of the global vector of fix ``fix_id``."""
        out = np.zeros(count)
        for i in range(count):
            p = self.lib.lammps_extract_fix(self.ptr, fix_id.encode(), 0, 1, i, 0)
            if not p:
                raise LiggghtsError(f"fix {fix_id} has no global vector entry {i}")
            out[i] = ctypes.cast(p, ctypes.POINTER(ctypes.c_double))[0]
            self.lib.lammps_free(ctypes.c_void_p(p))
        return out

    def close(self):
        if self.ptr.value:
            self.lib.lammps_close(self.ptr)
            self.ptr = ctypes.c_void_p()
        if self.mpi is not None:
            self.mpi.MPI_Finalize()
            self.mpi = None
