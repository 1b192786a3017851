"""``[resolution] timestep_margin``: the case's margin over the stability criterion, in place of its
cell's default (cylinder 2, periodic 1), checked where it enters."""
import tomllib

import pytest

from srmgen import deckplan, periodic, spec
from srmgen.errors import InputError
from srmgen.resolve import resolve

from support import DECKS


def _data(**resolution) -> dict:
    data = tomllib.loads((DECKS / "smoke.toml").read_text())
    data["material"]["gradation"] = str(DECKS / data["material"]["gradation"])
    data.setdefault("resolution", {}).update(resolution)
    return data


def _plan(data: dict):
    return deckplan.plan(resolve(spec.parse_spec(data)).inputs)


@pytest.mark.parametrize("margin", [1.0, 1.5, 3.0])
def test_the_margin_sets_the_step_below_the_same_criterion(margin):
    default, given = _plan(_data()), _plan(_data(timestep_margin=margin))
    assert given.timestep.dt_crit_s == pytest.approx(default.timestep.dt_crit_s, rel=1e-12)
    # whole steps per cycle round the step down: the margin is at least the one asked, within one step
    assert margin <= given.timestep.margin < margin * (1 + 1.0 / given.steps_per_cycle) + 1e-12
    assert default.timestep.margin == pytest.approx(2.0, rel=1e-3)
    assert given.steps_per_cycle == pytest.approx(default.steps_per_cycle * margin / 2.0, rel=1e-3)


def test_the_case_margin_wins_over_the_periodic_cells_default():
    data = _data(timestep_margin=2.0)
    data["specimen"]["cell"] = "periodic"
    inputs = resolve(spec.parse_spec(data)).inputs
    assert periodic.TIMESTEP_SAFETY == 1.0 and inputs.timestep_safety == 0.5


@pytest.mark.parametrize("resolution, field", [
    ({"timestep_margin": 0.99}, "resolution.timestep_margin"),      # unstable: below the criterion
    ({"timestep_margin": 101}, "resolution.timestep_margin"),
    ({"timestep_margin": "2"}, "resolution.timestep_margin"),
    ({"timestep_margin": 2, "timestep_s": 1e-6}, "resolution.timestep_margin"),
])
def test_a_bad_margin_names_the_field_and_the_range(resolution, field):
    with pytest.raises(InputError) as info:
        spec.parse_spec(_data(**resolution))
    assert info.value.field == field and info.value.allowed


def test_the_margin_is_kept_in_the_self_contained_spec():
    again = spec.parse_spec(spec.to_input_dict(spec.parse_spec(_data(timestep_margin=1.25))))
    assert again.resolution.timestep_margin == 1.25
    assert "timestep_margin" not in spec.to_input_dict(spec.parse_spec(_data()))["resolution"]


def test_a_rolling_spring_shortens_the_rotational_limit():
    """EPSD2's kr = kt reff^2 (reff = r/2 between equal spheres) adds a quarter to the rotation row:
    the undamped rotational frequency grows by sqrt(1.25); a zero coefficient leaves the step alone."""
    def choice(mu_r):
        data = _data()
        data["effects"] = ["rolling_resistance"]
        data["effect_parameters"] = {"rolling_resistance": {"coefficient": mu_r}}
        return _plan(data).timestep

    plain_, rolling, none = _plan(_data()).timestep, choice(0.3), choice(0.0)
    assert plain_.limited_by == rolling.limited_by == "rotation"
    assert rolling.omega_max_rad_s / plain_.omega_max_rad_s == pytest.approx(1.25 ** 0.5, rel=1e-12)
    assert 1.25 ** -0.5 <= rolling.dt_crit_s / plain_.dt_crit_s < 1.0
    assert none.dt_crit_s == plain_.dt_crit_s
