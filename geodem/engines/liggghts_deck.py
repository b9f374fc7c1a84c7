"""What LIGGGHTS reads: ``data.lmp``, ``properties.in``, the plates' STL files and the deck.

The specimen goes into a ``read_data`` file of ``atom_style hybrid granular
molecular``: ``Atoms`` lines ``id type x y z diameter density molecule``
(atom ID = particle index + 1, molecule = the glued group's number, 0 for
free particles), one bond type per bond (``Bonds``: ``id type i j``) and its
``Bond Coeffs`` ``K = k/2``, ``r0 = L`` (LAMMPS' harmonic energy is
``K (r - r0)^2``). Every number is written with ``repr``, so that the file
reads back to the same doubles (:func:`read_data`).

LIGGGHTS' linear contact (``hooke/stiffness``) takes one ``k_n`` per pair of
atom types, where the model's is ``k = pi/2 E r_ij`` per pair
(:func:`geodem.runtime.laws.contact_stiffness`). So the particles are put in
radius classes, geometric in ``r`` and narrow enough that a class's
``k_n`` is within ``stiffness_tolerance`` of every pair's own
(:func:`radius_classes`); each plate of a distinct stiffness is a type of
its own, whose ``k_n`` against a class is the plate law's
``scale pi/2 E r``. Bonded pairs are not affected: the driver compensates
their contact term exactly from the same table (``liggghts_model.npz``).
"""
import math
from pathlib import Path

import numpy as np

from .. import __version__
from ..runtime import contract
from ..runtime.laws import bodies_meet, contact_stiffness, local_damping_factors
from .liggghts_rules import (group_id, plate_id, servo_kp, servo_mobility, servo_speed_limit, servo_target, skin)
from . import external

DATA_FILE = "data.lmp"
DECK_FILE = "deck.in"
PLAIN_DECK_FILE = "plain.in"
PROPERTIES_FILE = "properties.in"
MODEL_FILE = "liggghts_model.npz"
INCLUDE_DIR = "liggghts_inputs"
#: Bonds a particle may carry in LIGGGHTS beyond those read (LIGGGHTS needs
#: the maximum up front; the data file's own maximum is added).
EXTRA_BONDS = 4


def _r(x):
    return repr(float(x))


def radius_classes(radius, tolerance):
    """Atom type (1-based) of each particle and each type's radius.

    The classes are geometric in ``r`` with a ratio ``(1 + tolerance)^2``
    and represented by their geometric middle, so that each particle's
    radius, and therefore each pair's ``r_ij``, is within ``tolerance``.
    """
    radius = np.asarray(radius, float)
    lo, hi = float(radius.min()), float(radius.max())
    if hi <= lo * (1.0 + tolerance) ** 2:
        return np.ones(len(radius), np.int64), np.array([math.sqrt(lo * hi)])
    width = 2.0 * math.log1p(tolerance)
    n = int(math.ceil(math.log(hi / lo) / width))
    cls = np.minimum((np.log(radius / lo) / width).astype(np.int64), n - 1)
    mid = lo * np.exp((np.arange(n) + 0.5) * width)
    used = np.unique(cls)                 # empty classes get no type
    remap = np.full(n, -1, np.int64)
    remap[used] = np.arange(len(used))
    return remap[cls] + 1, mid[used]


def stiffness_table(class_radius, plate_scales, youngs_modulus):
    """``k_n`` of every pair of types: classes first, then one type per plate scale."""
    nc, npl = len(class_radius), len(plate_scales)
    kn = np.zeros((nc + npl, nc + npl))
    r = np.asarray(class_radius, float)
    kn[:nc, :nc] = contact_stiffness(youngs_modulus, 0.5 * (r[:, None] + r[None, :]))
    for w, s in enumerate(plate_scales):
        kn[nc + w, :nc] = kn[:nc, nc + w] = contact_stiffness(youngs_modulus, r, s)
    return kn


def write_properties(path, kn, kt=None, friction=None):
    """``properties.in``: the contact law's per-type-pair tables (no dashpot; ``kt`` and
    ``friction`` tables where bodies meet, else none)."""
    t = len(kn)
    zeros = " ".join(["0.0"] * (t * t))

    def table(a):
        return zeros if a is None else " ".join(_r(x) for x in np.asarray(a).ravel())
    lines = ["# geodem: k_n per pair of atom types (radius classes, then plates; "
             "deck.in's header)",
             f"fix kn all property/global kn peratomtypepair {t} "
             + " ".join(_r(x) for x in kn.ravel()),
             f"fix kt all property/global kt peratomtypepair {t} {table(kt)}",
             f"fix gamman all property/global gamman peratomtypepair {t} {zeros}",
             f"fix gammat all property/global gammat peratomtypepair {t} {zeros}",
             f"fix friction all property/global coefficientFriction peratomtypepair {t} "
             f"{table(friction)}"]
    Path(path).write_text("\n".join(lines) + "\n")


def body_types(radius, body, tolerance):
    """Atom type (1-based) of each particle and each type's radius and body.

    Without bodies meeting, the radius classes (:func:`radius_classes`; body -1). Where
    they meet (a bed), a body's own copy of every class: LIGGGHTS' friction is per pair
    of types, and the stones meet with the bodies' friction where a stone's own pairs
    (its bonds, broken or not) have none.
    """
    cls, class_r = radius_classes(radius, tolerance)
    if not bodies_meet(body):
        return cls, class_r, np.full(len(class_r), -1, np.int64)
    # the (body, class) pairs that occur, not every body's copy of every class: 40
    # stones of a wide grading made 4802 types (tables of 23 million entries each)
    pairs, index = np.unique(np.column_stack([np.asarray(body, np.int64), cls]), axis=0,
                             return_inverse=True)
    return (index.ravel() + 1).astype(np.int64), class_r[pairs[:, 1] - 1], pairs[:, 0]


#: Most atom types a deck may have. LIGGGHTS reads a per-type-pair table (``properties.in``:
#: n^2 numbers on one line) in a time that grows faster than its length: 562 types (a
#: 40-stone bed at stiffness_tolerance 0.02) were read and stepped 7000 times in 27 s,
#: 2068 (the same bed at 0.005) were not read in 6 minutes.
MAX_TYPES = 1000


def check_types(n_classes, n_plates, radius, body, tolerance):
    """Refuse a deck of more than :data:`MAX_TYPES` atom types (``n_classes`` particle
    types of :func:`body_types`, ``n_plates`` plate types), naming the
    ``--stiffness-tolerance`` that would bring it under (a bed's types are its stones'
    radius classes)."""
    n_types = n_classes + n_plates
    if n_types <= MAX_TYPES:
        return
    from ..errors import GeodemError
    better = next((t for t in (0.01, 0.02, 0.05, 0.1, 0.2) if t > tolerance and
                   len(body_types(radius, body, t)[1]) + n_plates <= MAX_TYPES), None)
    raise GeodemError(
        f"LIGGGHTS: {n_types} atom types (the radius classes of stiffness_tolerance "
        f"{tolerance:g}{', each stone its own' if bodies_meet(body) else ''}) make per-type-"
        f"pair tables LIGGGHTS takes more than minutes to read (more than {MAX_TYPES} types; "
        "2068 were not read in 6 minutes)"
        + (f": run with --stiffness-tolerance {better:g} (each pair's k_n then within that "
           "fraction of pi/2 E r_ij)" if better else "")
        + "; the specimen built is kept in the run directory's specimen.npz "
          "(--set specimen.source=...)")


def contact_tables(kn, type_body, plate_friction, bodies):
    """(kt, friction) per pair of types where ``bodies`` meet, else (None, None): ``kt =
    tangential_ratio k_n``; friction ``bodies.friction`` between two bodies' types, 0
    within one, each plate type's own (``plate_friction``, after the particle types)."""
    if bodies is None:
        return None, None
    n = len(type_body)
    mu = np.zeros_like(kn)
    tb = np.asarray(type_body)
    mu[:n, :n] = np.where((tb[:, None] != tb[None, :]) & (tb[:, None] >= 0)
                          & (tb[None, :] >= 0), float(bodies.friction), 0.0)
    for w, f in enumerate(plate_friction):
        mu[n + w, :n] = mu[:n, n + w] = float(f)
    return float(bodies.tangential_ratio) * kn, mu


def box_bounds(pos, radius, plates, margin):
    """A box around the particles and plates (shrink-wrapped in the run)."""
    lo = (pos - radius[:, None]).min(axis=0)
    hi = (pos + radius[:, None]).max(axis=0)
    for p in plates:
        lo = np.minimum(lo, p.point)
        hi = np.maximum(hi, p.point)
    return lo - margin, hi + margin


def write_data(path, spec, atom_type, molecule, n_types, bounds):
    """``data.lmp`` of the specimen arrays ``spec`` (specimen.npz)."""
    pos, radius = spec["pos"], spec["radius"]
    bi, bj = spec["bond_i"], spec["bond_j"]
    n, m = len(radius), len(bi)
    per_atom = np.bincount(np.concatenate([bi, bj]), minlength=n).max() if m else 0
    lo, hi = bounds
    rho = _r(spec["density"])
    out = [f"geodem specimen ({n} particles, {m} bonds)", "",
           f"{n} atoms", f"{m} bonds", f"{n_types} atom types", f"{max(m, 1)} bond types",
           f"{int(per_atom) + EXTRA_BONDS} extra bond per atom", ""]
    out += [f"{_r(lo[k])} {_r(hi[k])} {a}lo {a}hi" for k, a in enumerate("xyz")]
    out += ["", "Atoms", ""]
    out += [f"{i + 1} {int(atom_type[i])} {_r(pos[i, 0])} {_r(pos[i, 1])} {_r(pos[i, 2])} "
            f"{_r(2.0 * radius[i])} {rho} {int(molecule[i])}" for i in range(n)]
    if m:
        out += ["", "Bonds", ""]
        out += [f"{b + 1} {b + 1} {int(bi[b]) + 1} {int(bj[b]) + 1}" for b in range(m)]
        out += ["", "Bond Coeffs", ""]
        out += [f"{b + 1} {_r(0.5 * spec['bond_stiffness'][b])} "
                f"{_r(spec['bond_rest_length'][b])}" for b in range(m)]
    else:
        out += ["", "Bond Coeffs", "", "1 0.0 0.0"]
    Path(path).write_text("\n".join(out) + "\n")


def read_data(path):
    """The arrays of a ``data.lmp`` written by :func:`write_data` (for checks)."""
    sections, cur = {}, None
    for ln in Path(path).read_text().splitlines()[1:]:
        s = ln.strip()
        if s in ("Atoms", "Bonds", "Bond Coeffs"):
            cur = sections.setdefault(s, [])
        elif s and cur is not None:
            cur.append(s.split())
    a = sections["Atoms"]
    out = {"atom_type": np.array([int(r[1]) for r in a]),
           "pos": np.array([[float(x) for x in r[2:5]] for r in a]),
           "radius": np.array([float(r[5]) for r in a]) / 2.0,
           "density": np.array([float(r[6]) for r in a]),
           "molecule": np.array([int(r[7]) for r in a])}
    b = sections.get("Bonds", [])
    c = {int(r[0]): (float(r[1]), float(r[2])) for r in sections["Bond Coeffs"]}
    out["bond_i"] = np.array([int(r[2]) - 1 for r in b], np.int64)
    out["bond_j"] = np.array([int(r[3]) - 1 for r in b], np.int64)
    out["bond_stiffness"] = np.array([2.0 * c[int(r[1])][0] for r in b])
    out["bond_rest_length"] = np.array([c[int(r[1])][1] for r in b])
    return out


def plate_square(plate, half):
    """The 4 corners of a plate's rectangle (``half``: half-size of an unbounded one)."""
    n = np.asarray(plate.normal, float)
    if plate.finite:
        t1 = np.asarray(plate.tangent, float)
        h1, h2 = plate.half_extents
    else:
        t1 = np.eye(3)[int(np.argmin(np.abs(n)))]
        t1 = t1 - np.dot(t1, n) * n
        t1 /= np.linalg.norm(t1)
        h1 = h2 = half
    t2 = np.cross(n, t1)
    c = np.asarray(plate.point, float)
    return [c + s1 * h1 * t1 + s2 * h2 * t2 for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1))]


def write_stl(path, plate, half):
    """A plate as two triangles (ASCII STL), normal into the specimen."""
    a, b, c, d = plate_square(plate, half)
    n = np.asarray(plate.normal, float)

    def facet(p, q, r):
        v = " ".join
        return (f"facet normal {v(_r(x) for x in n)}\nouter loop\n"
                + "".join(f"vertex {v(_r(x) for x in pt)}\n" for pt in (p, q, r))
                + "endloop\nendfacet\n")
    Path(path).write_text(f"solid {plate.name}\n" + facet(a, b, c) + facet(a, c, d)
                          + f"endsolid {plate.name}\n")


def plain_steps(lc, dt):
    """Loading steps of ``plain.in``: to ``stop.max_strain`` at the nominal strain rate,
    within the step budget (without the driver's stop rule, the budget alone would load
    a UCS example ~15 times past its 1.2 %)."""
    to_strain = math.ceil(lc.stop.max_strain / (lc.strain_rate_per_s * dt)) \
        if lc.strain_rate_per_s > 0 else lc.stop.max_steps
    return int(min(lc.stop.max_steps, to_strain))


def damping_increments(damping):
    """The deck's local damping: ``{"accelerating": ..., "braking": ...}``, or ``""`` for none.

    What ``fix addforce`` adds to a force component per unit force, as
    ``repr`` strings: :func:`geodem.runtime.laws.local_damping_factors` less
    one, ``-lambda`` while the force accelerates the motion and ``+lambda``
    while it brakes it. LIGGGHTS takes the sign of ``s = F (v + F/m dt/2)``
    in every step (an atom-style variable: the deck's one formula), adding
    nothing where ``s = 0``, as :func:`~geodem.runtime.laws.local_damping`.
    ``damping`` is the contract's :class:`~geodem.runtime.contract.Damping`.
    """
    if damping.kind != "local" or not damping.coefficient > 0:
        return ""
    accelerating, braking = local_damping_factors(float(damping.coefficient))
    return {"accelerating": _r(accelerating - 1.0), "braking": _r(braking - 1.0)}


def render(template, **values):
    """A template of ``templates/liggghts`` with undefined variables refused."""
    return external.render("liggghts", template, geodem_version=__version__, **values)


def _plate_key(plate, bodies):
    """What makes a plate's type its own: its stiffness, and where bodies meet its
    friction (elsewhere frictional plates are refused: liggghts_rules.unsupported)."""
    return (float(plate.stiffness_scale), float(plate.friction) if bodies else 0.0)


def _gravity(g):
    """``{"magnitude", "vector"}`` of ``fix gravity`` (``repr`` strings), or ``""``."""
    g = np.asarray(g, float)
    m = float(np.linalg.norm(g))
    if m == 0.0:
        return ""
    return {"magnitude": _r(m), "vector": [_r(x) for x in g / m]}


def write_deck(run_dir, spec, lc, params, options):
    """data.lmp, properties.in, the plates' STL files, deck.in, plain.in and
    liggghts_model.npz of a run directory whose inputs are written."""
    import shutil
    run_dir = Path(run_dir)
    radius = np.asarray(spec["radius"], float)
    pos = np.asarray(spec["pos"], float)
    body = np.asarray(spec["body"], np.int64) if "body" in spec \
        else np.full(len(radius), -1, np.int64)
    bodies = bodies_meet(body)
    atom_type, class_r, type_body = body_types(radius, body, options.stiffness_tolerance)
    # a plate type per stiffness (and, where bodies meet, friction: a bed's floor has some)
    keys = sorted({_plate_key(p, bodies) for p in lc.plates})
    check_types(len(class_r), len(keys), radius, body, options.stiffness_tolerance)
    kn = stiffness_table(class_r, [k[0] for k in keys], params.material.youngs_modulus)
    kt, friction = contact_tables(kn, type_body, [k[1] for k in keys],
                                  params.bodies if bodies else None)
    molecule = np.zeros(len(radius), np.int64)
    groups = []
    for k, g in enumerate(lc.groups):
        molecule[np.asarray(g.particles, np.int64)] = k + 1
        groups.append({"id": group_id(k), "molecule": k + 1, "name": g.name,
                       "velocity": [_r(v) for v in g.velocity]})
    span = float(np.ptp(pos, axis=0).max() + 2 * radius.max())
    vel_max = servo_speed_limit(params, radius)
    plates = []
    for w, p in enumerate(lc.plates):
        pid = plate_id(w)
        write_stl(run_dir / f"{pid}.stl", p, 2.0 * span)
        plates.append({"id": pid, "name": p.name, "file": f"{pid}.stl",
                       "type": len(class_r) + 1 + keys.index(_plate_key(p, bodies)),
                       "velocity": [_r(v) for v in p.velocity], "servo": None})
        if p.control == "pressure":
            force = servo_target(p.pressure_Pa * p.area_m2, p.pressure_Pa * p.area_m2)
            plates[-1]["servo"] = {
                "com": [_r(x) for x in p.point], "axis": [_r(x) for x in p.normal],
                "mass": _r(p.mass_kg), "target": _r(force), "vel_max": _r(vel_max),
                "kp": _r(servo_kp(force, vel_max, servo_mobility(
                    p, pos, radius, params.material.youngs_modulus)))}
    bounds = box_bounds(pos, radius, lc.plates, 0.5 * span)
    write_data(run_dir / DATA_FILE, spec, atom_type, molecule, len(kn), bounds)
    write_properties(run_dir / PROPERTIES_FILE, kn, kt, friction)
    inc = run_dir / INCLUDE_DIR
    shutil.rmtree(inc, ignore_errors=True)
    shutil.copytree(external.data_dir(INCLUDE_DIR), inc)
    common = dict(n_particles=len(radius), n_bonds=len(spec["bond_i"]), n_types=len(class_r),
                  plates=plates, groups=groups)
    (run_dir / DECK_FILE).write_text(render(
        "deck.in.j2", skin=_r(skin(params, radius)),
        ghost_cutoff=_r(2.0 * (2.0 * radius.max() + skin(params, radius))),
        dt=_r(params.timestep_s), half_dt=_r(0.5 * params.timestep_s),
        local_damping=damping_increments(params.damping),
        contact_file="contact_bodies.in" if bodies else "contact.in",
        tangential="history" if bodies else "no_history",
        gravity=_gravity(params.gravity), integrator="nve" if bodies else "nve/sphere",
        **common))
    (run_dir / PLAIN_DECK_FILE).write_text(render(
        "plain.in.j2", settle_steps=int(lc.settle_steps), record_interval=int(lc.record_interval),
        max_steps=plain_steps(lc, params.timestep_s), **common))
    np.savez(run_dir / MODEL_FILE, atom_type=atom_type, kn=kn, class_radius=class_r,
             type_body=type_body,
             plate_type=np.array([p["type"] for p in plates], np.int64),
             plate_name=np.array([p.name for p in lc.plates], dtype=str))
    contract.write(str(run_dir), options)
    return run_dir
