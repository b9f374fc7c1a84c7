"""The reference solver's state, grouped: named tuples of arrays that numba kernels take whole.

A kernel takes the groups it reads and writes (``particle_forces(p, b, nl,
law, stats)``) instead of thirty loose arrays. The tuples are immutable
(numba passes them by value) but their arrays are not: kernels write into the
arrays, and a group whose arrays are replaced (new neighbour list, new
loading groups) is rebuilt with ``_replace``. The walls' state
(:data:`~geodem.solver.walls.WallState`) lives in :mod:`geodem.solver.walls`,
next to the walls it is made of.
"""
from collections import namedtuple

#: Per particle: positions, velocities, angular velocities, forces and
#: torques (N, 3); radius, mass, and ``1 / mass`` (N; derived, taken by
#: :func:`~geodem.solver.integrate.inverse_masses` at the start of every run
#: call and by :func:`~geodem.solver.integrate.grow`); kinematic group (N, 0 =
#: free) and the groups' prescribed velocities (G + 1, 3); the ``body`` (N, int32) each
#: particle belongs to (a stone of a bed; -1: none), whose contacts with another body's
#: particles follow the bodies' law (:func:`~geodem.solver.bodies.body_push`).
ParticleState = namedtuple("ParticleState", ["pos", "vel", "omega", "force", "torque", "radius",
                                             "mass", "inv_mass", "group", "group_vel", "body"])

#: Per bond (M): its two particles ``i, j``, ``rest`` length, stiffness
#: ``k``, dashpot ``c``, breaking forces ``f_tension, f_compression``,
#: ``breakable`` and ``intact`` flags; per step the scalar ``force`` (dashpot
#: included; 0 once broken), ``push`` (M, 4): the force vector on ``j`` and
#: half ``F d`` (zero once broken; see :func:`~geodem.solver.gather.bond_forces`),
#: and the breakage ``mode`` of the last check. Per particle (N): intact bonds
#: ``count`` and at the start ``count0`` (Eq. 7/8; every break lowers both ends'
#: ``count``, so ``count0 - count`` is a particle's broken bonds), and the bonds of each
#: particle in CSR form (``p_start`` (N + 1), ``p_mid`` (N): where the
#: bonds it is the ``j`` of begin, after those it is the ``i`` of,
#: ``p_partner``, ``p_bond``; :func:`~geodem.solver.neighbors.bond_csr`) and,
#: where the bonds are in the order of their ``i``, ``i_first`` (N + 1): the
#: bonds particle ``n`` is the ``i`` of are ``i_first[n] .. i_first[n + 1]``
#: (empty where they are not in that order).
#: ``limits`` (M, 2): each bond's force limits now, ``(-tension, compression)``
#: strength, Eq. 6's times Eq. 7/8's factor (:func:`~geodem.solver.forces.force_limits`;
#: ``(-inf, inf)`` where unbreakable), derived from the rest by
#: :func:`~geodem.solver.forces.damaged_strengths` at the start of every run
#: call and after every break, for the bond pass's fused check.
#: The option of a confinement-dependent strength (``law.confinement > 0``):
#: ``pressure`` (N), each particle's mean stress from its intact bonds, and
#: ``confinement`` (M), each bond's confinement term [N], both set by
#: :func:`~geodem.solver.forces.confinement_terms` at every check step (zeros,
#: never written, without the option).
BondState = namedtuple("BondState", ["i", "j", "rest", "k", "c", "f_tension", "f_compression",
                                     "breakable", "intact", "force", "push", "mode", "count",
                                     "count0", "p_start", "p_mid", "p_partner", "p_bond",
                                     "i_first", "limits", "pressure", "confinement"])

#: Break events in the order they happened: bond, step, mode (M each, as a
#: bond breaks once) and the number logged so far (1-element array).
BreakLog = namedtuple("BreakLog", ["bond", "step", "mode", "count"])

#: The Verlet lists and what they were built from: CSR list of the unbonded
#: particle pairs (``start`` (N + 1), ``nbr``),
#: (particle, wall) pairs ``wall_i, wall_w``, the ``skin`` [m], positions and
#: radii at the rebuild, and the largest wall travel since (1-element array);
#: per list entry the tangential force ``shear`` (K, 3) of a contact between two bodies
#: (its history, carried over at each rebuild; (0, 3) where no two bodies meet).
Neighbours = namedtuple("Neighbours", ["start", "nbr", "wall_i", "wall_w", "skin",
                                       "pos_ref", "radius_ref", "wall_travel", "shear"])

#: Written by the force kernels, per particle: particle contacts, wall
#: contacts, largest overlap over the radius, half the virial trace.
Stats = namedtuple("Stats", ["contacts", "wall_contacts", "max_overlap", "virial"])

#: Material and damping, fixed for a Simulation: E of Eq. 2 [Pa], Coulomb
#: friction, viscous damping ratio, damping kind (``integrate.DAMP_*``),
#: Cundall coefficient, whether rotations are integrated, density [kg/m^3],
#: the progressive-failure law of Eq. 7/8 (alpha, b, sum variant), how the
#: bonds over strength at one check break (``forces.RESOLVE_*``), whether
#: a broken bond's contact pushes from ``min(L, r_i + r_j)`` (``rest_contact``)
#: instead of the sphere surfaces, and ``tan(phi_b)`` of the confinement-dependent
#: strength (``confinement``; 0: off); the body force per unit mass ``gravity``
#: (3-tuple [m/s^2]); whether particles of different bodies meet (``bodies``) and
#: their contacts' Coulomb coefficient ``body_friction`` and tangential stiffness over
#: the normal one, ``tangential_ratio`` (Cundall and Strack's spring).
Law = namedtuple("Law", ["youngs_modulus", "friction", "zeta", "damping", "local_damping",
                         "rotation", "density", "alpha", "b_max", "sum_variant", "resolution",
                         "rest_contact", "confinement", "gravity", "bodies", "body_friction",
                         "tangential_ratio"])

#: What may change between two calls of the run loop: the step, time step,
#: breakage check period (0 = never), stability check period and overlap
#: limit, growth rate (0 = none) and c_hat of Eq. 4, whether wall contacts
#: count for growth, whether FIRE relaxes, whether the force pass sums
#: each particle's virial (``Stats.virial``, for the mean pressure), and
#: whether the kernels run their serial twins (one numba thread,
#: :mod:`geodem.solver.twins`).
Control = namedtuple("Control", ["step0", "dt", "break_every", "check_every", "max_overlap",
                                 "growth_rate", "c_hat", "count_walls", "fire", "virial",
                                 "serial"])

#: Everything a step reads and writes except the walls and the control.
State = namedtuple("State", ["particles", "bonds", "breaks", "neighbours", "stats"])
