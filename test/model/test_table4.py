"""Table 4 of the paper (and the fig. 4 screen), reproduced by both deformation models.

Tolerances (issue "The traction model"): l_c, l_w, A, r_d within 2 %, beta within 0.2 deg,
z_c within 0.003 m, tau_max within 5 %.  Table 4 prints 3-4 significant figures and is not
self-consistent to better than ~0.6 % (2 r_d sin(beta) = 0.530 / 0.532 against l_c = 0.533 /
0.531), so 2 % is the honest resolution of a reproduction.  The reached values are pinned
tighter (0.1 %) so that a change to the solver is seen.
"""
import math

import pytest

from tire_traction.config import FIG4_SCREEN, U650_SANDY_LOAM, build_models, defaults, preset
from tire_traction.model.paper import FIG4, TABLE4


@pytest.fixture(scope="module")
def models():
    return build_models(defaults())


def _values(m):
    c = m.contact
    return {
        "contact_length_m": c.contact_length, "contact_width_m": c.contact_width,
        "deflection_m": c.deflection, "sinkage_m": c.sinkage, "contact_area_m2": c.area,
        "arc_radius_m": c.arc_radius, "centre_angle_deg": math.degrees(c.beta),
        "tau_max_kpa": c.tau_max / 1e3,
    }


@pytest.mark.parametrize("kind", ["constant", "elliptic"])
def test_table4_reproduced(models, kind):
    got = _values(models[kind])
    col = 0 if kind == "constant" else 1
    for key in ("contact_length_m", "contact_width_m", "contact_area_m2", "arc_radius_m"):
        assert got[key] == pytest.approx(TABLE4[key][col], rel=0.02), key
    assert got["centre_angle_deg"] == pytest.approx(TABLE4["centre_angle_deg"][col], abs=0.2)
    assert got["sinkage_m"] == pytest.approx(TABLE4["sinkage_m"][col], abs=0.003)
    assert got["deflection_m"] == pytest.approx(TABLE4["deflection_m"][col], abs=1e-12)
    assert got["tau_max_kpa"] == pytest.approx(TABLE4["tau_max_kpa"][col], rel=0.05)


# the values this implementation reaches (docs/model.md, residual table)
REACHED = {
    "constant": dict(contact_length_m=0.5285, contact_width_m=0.3000, contact_area_m2=0.1441,
                     arc_radius_m=1.3815, centre_angle_deg=11.028, sinkage_m=0.0255,
                     tau_max_kpa=53.46),
    "elliptic": dict(contact_length_m=0.5326, contact_width_m=0.3192, contact_area_m2=0.1545,
                     arc_radius_m=1.3644, centre_angle_deg=11.256, sinkage_m=0.0262,
                     tau_max_kpa=51.97),
}


@pytest.mark.parametrize("kind", ["constant", "elliptic"])
def test_table4_reached_values_pinned(models, kind):
    got = _values(models[kind])
    for key, value in REACHED[kind].items():
        assert got[key] == pytest.approx(value, rel=1e-3, abs=1e-4), key


def test_table4_deflection_is_consistent_with_eq11(models):
    for m in models.values():
        assert m.contact.deflection_check == pytest.approx(m.contact.deflection, abs=1e-9)
        c = m.contact
        # eq. (10) and (11) agree: z_c = r_d (1 - cos beta)
        assert c.sinkage == pytest.approx(c.arc_radius * (1 - math.cos(c.beta)), rel=1e-9)
        # eq. (1): both chords equal
        assert 2 * c.arc_radius * math.sin(c.beta) == pytest.approx(c.contact_length, rel=1e-9)


def test_table4_elliptic_width_eq7():
    # eq. (7) with b = 0.300, h = 0.307, z_p = 0.02 -> 0.3192 (table 4: 0.319)
    m = build_models(defaults(), kinds=("elliptic",))["elliptic"]
    assert m.contact.contact_width == pytest.approx(math.sqrt(0.09 + 2 * 0.307 * 0.02 - 0.0004))


def test_table4_elliptic_model_has_larger_area_and_lower_tau(models):
    # the paper's qualitative findings: l_w and A increase, r_d and tau_max decrease
    c, e = models["constant"].contact, models["elliptic"].contact
    assert e.contact_width > c.contact_width and e.area > c.area
    assert e.arc_radius < c.arc_radius and e.tau_max < c.tau_max
    assert e.beta > c.beta


def test_fig4_screen_configuration():
    """fig. 4: k = 105, z_p = 0.03, lug 0.025 m -> l_c 0.582, l_w 0.3283, r_d 1.700,
    beta 9.861 deg, A 0.1740, tau_max 49.635 (reached: 0.573, 0.3279, 1.738, 9.49, 0.1708,
    49.98; a second check of the k-in-kPa/cm^n reading, within 2.5 % / 0.4 deg)."""
    m = build_models(preset("fig4_screen"), kinds=("elliptic",))["elliptic"]
    c = m.contact
    assert c.contact_length == pytest.approx(FIG4["contact_length_m"], rel=0.02)
    assert c.contact_width == pytest.approx(FIG4["contact_width_m"], rel=0.002)
    assert c.arc_radius == pytest.approx(FIG4["arc_radius_m"], rel=0.025)
    assert math.degrees(c.beta) == pytest.approx(FIG4["centre_angle_deg"], abs=0.4)
    assert c.area == pytest.approx(FIG4["contact_area_m2"], rel=0.02)
    assert c.tau_max / 1e3 == pytest.approx(FIG4["tau_max_kpa"], rel=0.01)
    # the screen's lug pressure is k z_c^n of its own sinkage (k in kPa/cm^n): k = 105
    assert 105.0 * (FIG4["sinkage_m"] * 100) ** 1.3 == pytest.approx(
        FIG4["lug_pressure_kpa"], rel=1e-5)
    # lug and tread-band pressure at the centre: k z_c^n and k (z_c - lug)^n
    # (here z_c = 0.0238 m < lug height: the tread band does not touch, band pressure 0)
    assert c.peak_pressure > 0 and c.band_pressure == 0.0


def test_presets_equal_defaults():
    d = defaults()
    for key, value in U650_SANDY_LOAM.items():
        assert d[key] == value
    assert FIG4_SCREEN["soil.k"] == 105.0
    assert FIG4_SCREEN["tyre.deflection_m"] == FIG4["deflection_set_m"] == 0.03
    assert FIG4_SCREEN["tyre.lug_height_m"] == FIG4["lug_height_m"] == 0.025
