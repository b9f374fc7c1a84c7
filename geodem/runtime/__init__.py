"""Code that engine runtimes share: numpy and the standard library only.

The modules here are imported by the reference engine and copied into every
YADE run directory (under a ``geodem_`` name), so that a quantity is
measured, and a file laid out, once for all engines.
"""
