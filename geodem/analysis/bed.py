"""What a bed of stones did: settlement, broken bonds per stone, fragments, breakage index.

A *fragment* is a connected set of one stone's particles joined by intact bonds (no bond
joins two stones, so none spans two). Its size is the equivalent diameter of its mass at
the stones' apparent density, ``d = (6 m / (pi rho_a))^(1/3)`` with ``rho_a`` the stones'
particle mass over their polyhedra's volume: an unbroken stone's size is the equivalent
diameter the grading drew for it. The grading after a test sieves the fragments by that
size on the bed's own sieves; the breakage index is Marsal's (1967): the sum, over the
sieve intervals, of the positive decreases of the percentage of mass retained.

Everything is computed from files every engine writes (specimen.npz, history.csv,
breaks.csv, final_state.npz), so it is the same for every engine; so are the force chains
between the stones (:mod:`geodem.analysis.force_chains`, ``force_chains.csv``).
"""
import numpy as np
import pandas as pd

from ..engines.rundir import BED

#: Columns of bed_history.csv, one row per history row.
BED_HISTORY_COLUMNS = ("step", "time_s", "load_cycle", "settlement_m", "axial_force_N",
                       "bonds_broken", "stones_broken", "fragments", "largest_fragment_kg",
                       "fines_kg", "breakage_index")


def fragments(n, bond_i, bond_j, intact):
    """(N,) fragment label of each of ``n`` particles: connected components of the intact
    bonds (a particle with no intact bond is a fragment of its own)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    i, j = np.asarray(bond_i)[intact], np.asarray(bond_j)[intact]
    g = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    return connected_components(g, directed=False)[1]


#: What result.json's ``bed.settling`` repeats of the specimen's settling.
SETTLING_KEYS = ("settle_steps", "settle_steps_by_phase", "settle_time_s", "settle_gravity",
                 "unbalanced_force_ratio")


def stones_broken(fragment_table, stones):
    """The stones split into more than one fragment (a stone whose broken bonds still
    leave it in one piece is damaged, not broken: its bonds broken are in stones.csv)."""
    return int((np.bincount(fragment_table["stone"], minlength=stones) > 1).sum())


def fragment_table(labels, body, mass, apparent_density):
    """One row per fragment: its stone, particles, mass [kg] and size [m]."""
    df = pd.DataFrame({"fragment": labels, "stone": body, "mass_kg": mass})
    t = df.groupby("fragment").agg(stone=("stone", "first"), particles=("mass_kg", "size"),
                                   mass_kg=("mass_kg", "sum")).reset_index()
    t["size_m"] = (6.0 * t["mass_kg"] / (np.pi * apparent_density)) ** (1.0 / 3.0)
    return t


def grading(sizes, masses, sieves):
    """Mass fraction passing each sieve (0-1)."""
    sizes, masses = np.asarray(sizes, float), np.asarray(masses, float)
    total = masses.sum()
    return np.array([masses[sizes < s].sum() / total for s in sieves])


def marsal_index(before, after):
    """Marsal's breakage index [%] of two gradings (fractions passing the same sieves):
    the sum of the positive decreases of the percentage retained in each interval (the
    coarsest interval is what lies above the largest sieve)."""
    def retained(passing):
        p = np.append(np.asarray(passing, float), 1.0)
        return 100.0 * np.diff(np.concatenate([[0.0], p]))[::-1]
    d = retained(before) - retained(after)
    # below 1e-9 % a decrease is the order the masses were summed in (the fragments of
    # unbroken stones against the stones: 4e-15 % seen), not a grain that moved
    return float(d[d > 1e-9].sum())


class BedState:
    """A run's bed: its specimen's stones and bonds and the breaks in order."""

    def __init__(self, specimen, breaks):
        p, b = specimen.particles, specimen.bonds
        info = specimen.info["bed"]
        self.n = len(p)
        self.body, self.mass = p.body, p.mass
        self.bi, self.bj = b.i, b.j
        self.rho = float(info["apparent_density_kg_m3"])
        self.sieves = np.asarray(info["sieves_m"], float)
        self.stones = int(info["n_stones"])
        self.break_step = np.full(len(b), np.iinfo(np.int64).max)
        if len(breaks):
            self.break_step[breaks["bond"].to_numpy(np.int64)] = breaks["step"].to_numpy(np.int64)
        self.bond_stone = p.body[b.i]
        t0 = self.table(np.ones(len(b), bool))
        self.before = grading(t0["size_m"], t0["mass_kg"], self.sieves)

    def table(self, intact):
        """The fragment table (:func:`fragment_table`) of the bonds ``intact``."""
        return fragment_table(fragments(self.n, self.bi, self.bj, intact), self.body,
                              self.mass, self.rho)

    def at(self, step):
        """(intact (M,), fragment table) after ``step``."""
        intact = self.break_step > step
        return intact, self.table(intact)

    def row(self, step):
        intact, t = self.at(step)
        broken = ~intact
        after = grading(t["size_m"], t["mass_kg"], self.sieves)
        single = t["particles"] == 1
        return {"bonds_broken": int(broken.sum()),
                "stones_broken": stones_broken(t, self.stones),
                "fragments": int(len(t)), "largest_fragment_kg": float(t["mass_kg"].max()),
                "fines_kg": float(t.loc[single, "mass_kg"].sum()),
                "breakage_index": marsal_index(self.before, after)}


def cycle_table(history):
    """Settlement at each cycle's top (largest force) and bottom (its end), per cycle."""
    rows = []
    for c, h in history.groupby("load_cycle"):
        top = h.loc[h["axial_force_N"].idxmax()]
        rows.append({"cycle": int(c), "force_high_N": float(top["axial_force_N"]),
                     "settlement_at_high_m": float(top["settlement_m"]),
                     "settlement_at_end_m": float(h["settlement_m"].iloc[-1]),
                     "step_end": int(h["step"].iloc[-1])})
    return pd.DataFrame(rows)


def bed_measures(run_dir, res, specimen):
    """The bed's tables (bed_history.csv, stones.csv, fragments.csv, grading.csv,
    cycles.csv in ``run_dir``) and its metrics (a dict for result.json)."""
    from pathlib import Path

    from ..runtime.loop import FINAL_STATE
    run_dir = Path(run_dir)
    h, br = res.history, res.breaks
    bed = BedState(specimen, br)
    # a row's fragments change only where a bond broke: recount only there
    rows, last, cache = [], None, None
    steps = np.sort(bed.break_step)
    for _, r in h.iterrows():
        n_broken = int(np.searchsorted(steps, r["step"], side="right"))
        if cache is None or n_broken != last:
            cache, last = bed.row(r["step"]), n_broken
        rows.append({"step": int(r["step"]), "time_s": r["time_s"],
                     "load_cycle": int(r["load_cycle"]), "settlement_m": r["settlement_m"],
                     "axial_force_N": r["axial_force_N"], **cache})
    bh = pd.DataFrame(rows, columns=list(BED_HISTORY_COLUMNS))
    bh.to_csv(run_dir / BED.history, index=False)
    with np.load(run_dir / FINAL_STATE) as d:
        intact = np.asarray(d["intact"], bool)
    t = bed.table(intact)
    t.to_csv(run_dir / BED.fragments, index=False)
    broken = ~intact
    st = pd.DataFrame({"stone": np.arange(bed.stones),
                       "particles": np.bincount(bed.body, minlength=bed.stones),
                       "mass_kg": np.bincount(bed.body, weights=bed.mass, minlength=bed.stones),
                       "bonds": np.bincount(bed.bond_stone, minlength=bed.stones),
                       "bonds_broken": np.bincount(bed.bond_stone[broken],
                                                   minlength=bed.stones),
                       "fragments": np.bincount(t["stone"], minlength=bed.stones)})
    st.to_csv(run_dir / BED.stones, index=False)
    after = grading(t["size_m"], t["mass_kg"], bed.sieves)
    pd.DataFrame({"sieve_m": bed.sieves, "passing_before": bed.before,
                  "passing_after": after}).to_csv(run_dir / BED.grading, index=False)
    cyc = cycle_table(h)
    cyc.to_csv(run_dir / BED.cycles, index=False)
    chains = _chains(run_dir, specimen, res.params.material.youngs_modulus)
    last = h.iloc[-1]
    return {"settlement_m": float(last["settlement_m"]),
            "max_platen_force_N": float(h["axial_force_N"].max()),
            # the last cycle ends after its row (the loop counts it, then stops)
            "load_cycles": int(last["load_cycle"]) + int(res.status is not None
                                                        and res.status.stop_reason == "cycles"),
            "bonds_broken": int(broken.sum()),
            "stones_broken": stones_broken(t, bed.stones),
            "fragments": int(len(t)),
            "breakage_index_marsal": marsal_index(bed.before, after),
            "bed": {"stones": bed.stones, "stones_broken": stones_broken(t, bed.stones),
                    "stones_with_broken_bonds": int((st["bonds_broken"] > 0).sum()),
                    "fragments": int(len(t)), "fragment_mass_kg": float(t["mass_kg"].sum()),
                    "stone_mass_kg": float(st["mass_kg"].sum()),
                    "breakage_index_marsal": marsal_index(bed.before, after),
                    "permanent_settlement_per_cycle_m": _per_cycle(cyc),
                    "force_chains": chains,
                    # how the heap came to rest (construct/settling.settle), before this run
                    "settling": {k: specimen.info["bed"][k] for k in SETTLING_KEYS}}}


def _chains(run_dir, specimen, youngs_modulus):
    """force_chains.csv of the settled bed (``settled``) and of the run's end (``final``),
    and the chains' measures of each."""
    from ..runtime.loop import FINAL_STATE
    from .force_chains import chain_statistics, chain_table
    p = specimen.particles
    with np.load(run_dir / FINAL_STATE) as d:
        final = np.asarray(d["pos"], float)
    tables = {when: chain_table(pos, p.radius, p.body, youngs_modulus)
              for when, pos in (("settled", p.pos), ("final", final))}
    pd.concat([t.assign(state=when) for when, t in tables.items()],
              ignore_index=True).to_csv(run_dir / BED.force_chains, index=False)
    return {when: chain_statistics(t) for when, t in tables.items()}


def bed_status(m):
    """A bed's status in the result ``m`` (changed in place): it is loaded to a stress, a
    strain or its cycles, not meant to fail, and its peak is no strength
    (``peak_stress_Pa`` stays None). The rock analysis's ``no_failure`` is ``ok``; its
    ``no_data`` for rows that are all dynamic (a sleeper on one stone of a loose heap) is
    ``ok`` with a warning that the settlement depends on the loading rate there."""
    if m["status"] == "no_failure":
        m["status"] = "ok"
    elif m["status"] == "no_data" and "dynamic" in (m.get("no_data_reason") or ""):
        m["status"] = "ok"
        m["warnings"].append("not quasi-static: every history row is dynamic (the bed's "
                             "kinetic energy above analysis.dynamic_ratio of the frame's "
                             "work), so its settlement depends on the loading rate: lower "
                             "test.strain_rate")


def _per_cycle(cyc):
    """Mean growth of the settlement at a cycle's end over the cycles after the first
    (None with fewer than three)."""
    if len(cyc) < 3:
        return None
    s = cyc["settlement_at_end_m"].to_numpy(float)[1:]
    return float((s[-1] - s[0]) / (len(s) - 1))
