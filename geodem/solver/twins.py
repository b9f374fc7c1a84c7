"""Serial compiles of parallel kernels, for a run on one thread.

numba enters a parallel region at every ``prange`` loop, even on one
thread: about 1 us a region on this machine's OpenMP layer, 1 ns a
particle-step for each of a step's kernels on a 1000-particle specimen.
A kernel's serial twin is the same source compiled without ``parallel``
(``prange`` is then ``range``): the same arithmetic in the same order, so
the same bits as the parallel kernel on any number of threads.
"""
import types

import numba as nb


def one_thread():
    """Whether numba runs this thread's kernels on one thread: then the serial twins run
    (``Control.serial``)."""
    return nb.get_num_threads() == 1


def serial_twin(func, name):
    """``func`` (a kernel's Python source, ``prange`` loops and all) compiled serially as ``name``.

    The copy carries its own name because numba's on-disk cache keys a
    function by its qualified name and line, not by its compile options:
    the parallel and the serial compile of one function object would take
    each other's cache entries.
    """
    twin = types.FunctionType(func.__code__, func.__globals__, name, func.__defaults__,
                              func.__closure__)
    twin.__qualname__ = name
    twin.__doc__ = f"Serial twin of :func:`{func.__name__}` (:mod:`geodem.solver.twins`)."
    twin.__module__ = func.__module__
    return nb.njit(cache=True)(twin)
