"""Mohr-Coulomb envelopes (geodem.analysis.envelope) on synthetic peak strengths."""
import math

import numpy as np
import pytest

from geodem.analysis.envelope import mohr_coulomb


def _sigma_1(sigma_3, phi_deg, c):
    s = math.sin(math.radians(phi_deg))
    q = (1 + s) / (1 - s)
    return 2 * c * math.sqrt(q) + q * np.asarray(sigma_3, float)


def test_a_known_friction_angle_and_cohesion_are_recovered():
    s3 = np.array([0.0, 1e6, 10e6, 50e6])
    env = mohr_coulomb(s3, _sigma_1(s3, 35.0, 40e6))
    assert env["fit"]["friction_angle_deg"] == pytest.approx(35.0, abs=1e-9)
    assert env["fit"]["cohesion_Pa"] == pytest.approx(40e6, rel=1e-9)
    assert env["fit"]["r_squared"] == pytest.approx(1.0)
    assert [p["friction_angle_deg"] for p in env["pairs"]] == pytest.approx([35.0] * 3)


def test_a_curved_envelope_gives_falling_angles_between_neighbours():
    """The paper's granite: 49 deg at 1 MPa, 31 deg at 10 MPa (Table 1): an envelope
    that bends. Pairs (0, 1) at 49 deg and (1, 10) at 31 deg are told apart; several
    seeds per confinement enter the pairs by their mean."""
    s3 = [0.0, 1e6, 10e6]
    s1_01 = _sigma_1([0.0, 1e6], 49.0, 50e6)
    q31 = (1 + math.sin(math.radians(31))) / (1 - math.sin(math.radians(31)))
    s1_10 = s1_01[1] + q31 * 9e6
    pts3 = np.repeat(s3, 2)
    pts1 = np.array([s1_01[0] - 5e6, s1_01[0] + 5e6, s1_01[1] - 1e6, s1_01[1] + 1e6,
                     s1_10 - 2e6, s1_10 + 2e6])
    env = mohr_coulomb(pts3, pts1)
    angles = [p["friction_angle_deg"] for p in env["pairs"]]
    assert angles == pytest.approx([49.0, 31.0], abs=1e-9)
    assert env["fit"]["r_squared"] < 1.0


def test_bad_input_is_refused_and_no_friction_is_none():
    with pytest.raises(ValueError, match="two confinements"):
        mohr_coulomb([1e6, 1e6], [2e8, 2.1e8])
    with pytest.raises(ValueError, match="one length"):
        mohr_coulomb([0.0, 1e6], [2e8])
    with pytest.raises(ValueError, match="finite"):
        mohr_coulomb([0.0, float("nan")], [2e8, 2.1e8])
    env = mohr_coulomb([0.0, 10e6], [2e8, 2e8])       # strength independent of confinement
    assert env["pairs"][0]["friction_angle_deg"] is None


def test_tension_positive_data_is_refused():
    with pytest.raises(ValueError, match="compression is positive"):
        mohr_coulomb([0.0, 1e6], [-2e8, -2.1e8])
