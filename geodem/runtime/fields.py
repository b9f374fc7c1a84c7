"""The one way a typed record declares a field: the scene's sections
(:func:`geodem.scene.fields.param`) and the run directory's contract
(:mod:`geodem.runtime.contract`) both build on :func:`declare`.

A field carries its one-line ``doc``, its ``kind`` (how a value is read:
a unit kind in a scene, a value type in the contract) and its ``choices``
(the names a string may take: one tuple, shared by the scene and the
contract, e.g. :data:`geodem.runtime.contract.DAMPING_KINDS`). Stdlib only:
it travels into run directories with the runtime.
"""
import dataclasses


def declare(doc, kind=None, choices=None, default=dataclasses.MISSING, **checks):
    """A dataclass field with ``doc``, ``kind``, ``choices`` and any ``checks`` in its metadata.

    ``default``: required when MISSING; a list or dict default is copied for
    each instance.
    """
    meta = dict(doc=doc, kind=kind, choices=None if choices is None else tuple(choices),
                **checks)
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda d=default: type(d)(d), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)
