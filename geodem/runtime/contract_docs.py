"""The contract's tables for ``docs/run_directory.md``, generated from its fields' docs.

``python -m geodem.runtime.contract_docs`` prints them; ``tests/unit/test_contract.py``
checks the docs hold them.
"""
import dataclasses

from .contract import (AnalysisSettings, BondStrength, Bodies, BreakCheck, Confinement, Cycles,
                       Damping, Group, LiggghtsRun, LoadCase, Material, Measure, Params, Plate,
                       Progressive, RunStatus, SolverSettings, Stop)


def _kind_name(kind):
    if isinstance(kind, tuple):
        return f"list of {kind[0].__name__}"
    if isinstance(kind, type):
        return kind.__name__
    return {"vec3": "[x, y, z]", "floats": "list of numbers", "ints": "list of integers",
            "strs": "list of strings", "float": "number", "int": "integer", "bool": "bool",
            "str": "string"}[kind]


def markdown():
    """The contract's tables for docs/run_directory.md (one per record)."""
    out = []
    for cls in (LoadCase, Group, Plate, Measure, Stop, AnalysisSettings, Confinement, Cycles,
                Params, Material, Damping, Progressive, BreakCheck, BondStrength, Bodies,
                SolverSettings,
                RunStatus,
                LiggghtsRun):
        out.append(f"#### `{cls.__name__}`\n")
        out.append((cls.__doc__ or "").strip().splitlines()[0] + "\n")
        out.append("| key | type | meaning |\n|---|---|---|")
        for f in dataclasses.fields(cls):
            m = f.metadata
            doc = m["doc"] + (f" (one of {', '.join(m['choices'])})" if m["choices"] else "")
            out.append(f"| `{f.name}` | {_kind_name(m['kind'])} | {doc} |")
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":          # python -m geodem.runtime.contract_docs: the tables
    print(markdown())
