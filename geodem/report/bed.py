"""The bed's figures and VTK files (from the tables of :mod:`geodem.analysis.bed`).

- ``settlement.png``: the platen's force against its settlement, and the settlement at
  each cycle's top and end against the cycle number;
- ``grading.png``: the grading before and after, on the bed's sieves;
- ``broken_bonds.png``: the bonds broken in each stone, over its bonds;
- ``force_chains.png``: the normal forces between stones, settled and at the run's end,
  as lines between the stones' centres seen from above and from the side, their width
  the force;
- ``bed_initial.vtu``, ``bed_final.vtu``: the particles with their stone and fragment
  (ParaView: Glyph filter, scale by ``radius``, colour by ``stone`` or ``fragment``);
  ``force_chains_final.vtu``: each contact between two stones a line between the two
  particles' centres with its ``normal_force_N`` (ParaView: Tube filter, radius by it;
  not written where no two stones touch).
"""
from pathlib import Path

import numpy as np

from ..engines.rundir import BED


def write_bed_figures(run_dir, specimen, youngs_modulus):
    """Draw the bed's figures and write its VTK files into ``run_dir`` (``youngs_modulus``
    the contacts' E, for the force chains)."""
    import pandas as pd

    from .style import pyplot
    plt = pyplot()
    run_dir = Path(run_dir)
    h = pd.read_csv(run_dir / BED.history)
    cyc = pd.read_csv(run_dir / BED.cycles)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    a.plot(1e3 * h["settlement_m"], 1e-3 * h["axial_force_N"], lw=1)
    a.set_xlabel("settlement [mm]")
    a.set_ylabel("platen force [kN]")
    if len(cyc) > 1:
        b.plot(cyc["cycle"], 1e3 * cyc["settlement_at_end_m"], "o-", ms=3, label="cycle end")
        b.plot(cyc["cycle"], 1e3 * cyc["settlement_at_high_m"], "s-", ms=3, label="top")
        b.legend()
    else:
        b.plot(1e3 * h["settlement_m"], h["bonds_broken"], lw=1)
        b.set_ylabel("bonds broken")
    b.set_xlabel("cycle" if len(cyc) > 1 else "settlement [mm]")
    if len(cyc) > 1:
        b.set_ylabel("settlement [mm]")
    fig.suptitle(f"{run_dir.name}: settlement")
    fig.savefig(run_dir / BED.settlement_figure, dpi=120)
    plt.close(fig)
    g = pd.read_csv(run_dir / BED.grading)
    fig, ax = plt.subplots(figsize=(5, 4), layout="constrained")
    ax.semilogx(1e3 * g["sieve_m"], 100 * g["passing_before"], "o-", label="before")
    ax.semilogx(1e3 * g["sieve_m"], 100 * g["passing_after"], "s--", label="after")
    ax.set_xticks(1e3 * g["sieve_m"], [f"{x:g}" for x in 1e3 * g["sieve_m"]])
    ax.minorticks_off()
    ax.set_xlabel("sieve [mm]")
    ax.set_ylabel("passing by mass [%]")
    ax.legend()
    fig.savefig(run_dir / BED.grading_figure, dpi=120)
    plt.close(fig)
    st = pd.read_csv(run_dir / BED.stones)
    fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
    ax.bar(st["stone"], 100 * st["bonds_broken"] / st["bonds"].clip(lower=1))
    ax.set_xlabel("stone")
    ax.set_ylabel("bonds broken [%]")
    fig.savefig(run_dir / BED.broken_bonds_figure, dpi=120)
    plt.close(fig)
    from ..runtime.loop import FINAL_STATE
    with np.load(run_dir / FINAL_STATE) as d:
        final, intact = np.asarray(d["pos"], float), np.asarray(d["intact"], bool)
    _force_chain_figure(plt, run_dir, specimen, final)
    _vtk(run_dir, specimen, final, intact, youngs_modulus)


def _force_chain_figure(plt, run_dir, specimen, final):
    """force_chains.png: settled and final (positions ``final``), seen from above (x-y)
    and from the side (x-z), each pair of stones in contact a line between their
    centres."""
    import pandas as pd
    p = specimen.particles
    chains = pd.read_csv(run_dir / BED.force_chains)
    w = np.bincount(p.body, weights=p.mass)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), layout="constrained",
                             height_ratios=(2, 1))
    for col, (when, pos) in enumerate((("settled", p.pos), ("final", final))):
        t = chains[chains["state"] == when]
        centre = 1e3 * np.stack([np.bincount(p.body, weights=p.mass * pos[:, k]) / w
                                 for k in range(3)], 1)
        top = float(t["normal_force_N"].max()) if len(t) else 1.0
        for row, k in enumerate((1, 2)):
            ax = axes[row, col]
            ax.scatter(centre[:, 0], centre[:, k], s=8, c="0.5", zorder=3)
            for a, b, f in zip(t["stone_a"], t["stone_b"], t["normal_force_N"]):
                ax.plot(centre[[a, b], 0], centre[[a, b], k], color="C3",
                        lw=0.3 + 4.0 * f / top, solid_capstyle="round")
            ax.set_ylabel(f"{'xyz'[k]} [mm]")
            ax.set_xlabel("x [mm]")
        axes[0, col].set_aspect("equal")
        axes[0, col].set_title(f"{when}: {len(t)} pairs of stones in contact, largest "
                               f"{top:.3g} N" if len(t) else f"{when}: no stones in contact")
    fig.suptitle(f"{run_dir.name}: normal forces between stones from above and from the "
                 "side (line width: the force over its panel's largest)")
    fig.savefig(run_dir / BED.force_chains_figure, dpi=120)
    plt.close(fig)


def _vtk(run_dir, specimen, pos, intact, youngs_modulus):
    """bed_initial.vtu, bed_final.vtu (the final positions ``pos``, bonds ``intact``) and
    force_chains_final.vtu."""
    from ..analysis.bed import fragments
    from ..analysis.force_chains import stone_contacts
    from .vtk import write_bonds, write_spheres
    p, b = specimen.particles, specimen.bonds
    write_spheres(run_dir / BED.initial_vtk, p.pos, p.radius, stone=p.body,
                  fragment=p.body)
    write_spheres(run_dir / BED.final_vtk, pos, p.radius, stone=p.body,
                  fragment=fragments(len(p), b.i, b.j, intact))
    i, j, force, _ = stone_contacts(pos, p.radius, p.body, youngs_modulus)
    if len(i):   # (a VTK file of no cells does not read back)
        write_bonds(run_dir / BED.force_chains_vtk, pos, i, j,
                    normal_force_N=np.linalg.norm(force, axis=1))
