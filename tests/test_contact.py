import math

import pytest

from srmgen import contact
from srmgen.errors import InputError


def test_table8_matches_paper(paper):
    for key, row in paper["contact"].items():
        if key == "note":
            continue
        phases = tuple(key.split("_"))
        props = contact.TABLE8[contact.pair_key(*phases)]
        assert (props.e_mpa, props.k_ratio, props.friction) == (row["E_MPa"], row["k_ratio"], row["friction"])


def test_ball_ball_by_hand():
    # soil (R=1 mm) on stone (R=4 mm): r = 1 mm, L = 5 mm, E* = 10 MPa
    expected = math.pi * 0.001**2 * 10e6 / 0.005
    assert contact.normal_stiffness(10, 0.001, 0.004) == pytest.approx(expected, rel=1e-12)
    assert contact.normal_stiffness(10, 0.004, 0.001) == pytest.approx(expected, rel=1e-12)
    law = contact.contact_law(contact.AtomType(1, "soil", 0.001, 2650), contact.AtomType(2, "stone", 0.004, 2650))
    assert law.kn_n_per_m == pytest.approx(expected)
    assert law.kt_n_per_m == pytest.approx(expected / 3.0)
    assert law.friction == 0.55


def test_ball_facet_by_hand():
    # stone R = 6 mm on a wall facet: A = pi R^2, L = R -> kn = pi R E*
    law = contact.contact_law(contact.AtomType(1, "stone", 0.006, 2650), contact.AtomType(2, "wall"))
    assert law.kn_n_per_m == pytest.approx(math.pi * 0.006 * 10e6)
    assert law.kt_n_per_m == pytest.approx(math.pi * 0.006 * 10e6 / 3.0)
    assert law.friction == 0.3


def test_equal_spheres_and_damping_ratio():
    r, rho = 0.002, 2650.0
    law = contact.contact_law(contact.AtomType(1, "soil", r, rho), contact.AtomType(2, "soil", r, rho), damping_ratio=0.2)
    assert law.kn_n_per_m == pytest.approx(math.pi * r * 6e6 / 2)
    m_eff = 0.5 * 4 / 3 * math.pi * r**3 * rho
    # gamma * m_eff = 2 zeta sqrt(k m_eff)
    assert law.gamman_per_s * m_eff == pytest.approx(2 * 0.2 * math.sqrt(law.kn_n_per_m * m_eff))


def test_table_covers_all_pairs():
    types = [contact.AtomType(1, "soil", 0.001, 2650), contact.AtomType(2, "soil", 0.002, 2650),
             contact.AtomType(3, "stone", 0.006, 2650), contact.AtomType(4, "wall")]
    laws = contact.contact_table(types)
    assert set(laws) == {(1, 1), (1, 2), (1, 3), (1, 4), (2, 2), (2, 3), (2, 4), (3, 3), (3, 4)}
    assert laws[(1, 2)].kn_n_per_m == pytest.approx(math.pi * 0.001**2 * 6e6 / 0.003)
    with pytest.raises(InputError, match="consecutive"):
        contact.contact_table([contact.AtomType(2, "soil", 0.001, 2650)])
