"""Table 5 (net traction half) against table 2, from the pure model at table 2's slips.

Two kinds of numbers, kept apart:

* the paper's (``model.paper.TABLE5``): r2 0.923 / 0.924, Pw95CI 66.7 / 55.6 %, MAD 0.354 /
  0.356 kN, RMSD 0.480 / 0.438 kN, MSAD 3.122 / 3.065.  The code does not reach them all;
  what docs/model.md and README claim about them is asserted as claimed: r2 below the
  paper's by less than 0.01, MAD, RMSD and MSAD below (better than) the paper's, Pw95CI
  below it;
* this code's own output with the documented interpretations (docs/model.md "Residuals"),
  pinned to table 5's printed precision as a regression pin (``REGRESSION_PIN``): a change
  of any of them is a change of the model, to be documented.  These are not the paper's.

The acceptance bounds (r2 >= 0.90, MAD <= 0.45 kN, RMSD <= 0.55 kN) are the replay issue's.
"""
import numpy as np
import pytest

from tire_traction.analysis import metrics
from tire_traction.config import build_models, defaults
from tire_traction.model import paper

# table 2: slip %, mean kN, standard error kN, 95 % CI half-width kN
TABLE2 = np.array([
    [6, 1.8033, 0.095, 0.2179], [9, 2.3744, 0.116, 0.2684], [14, 3.1033, 0.082, 0.1891],
    [17, 3.3067, 0.121, 0.2797], [18, 3.6855, 0.116, 0.2680], [20, 4.3122, 0.175, 0.4029],
    [25, 4.6777, 0.087, 0.2003], [26, 4.7567, 0.114, 0.2636], [29, 5.8800, 0.141, 0.3249],
])


def test_table2_is_the_papers():
    assert np.array_equal(TABLE2, np.array(paper.TABLE2)) and paper.N_MEASUREMENTS == 9


#: this code's output (docs/model.md, README "reached"): r2, Pw95CI %, MAD kN, RMSD kN, MSAD
REGRESSION_PIN = {
    "constant": (0.918, 55.6, 0.281, 0.394, 2.311),
    "elliptic": (0.918, 33.3, 0.307, 0.356, 2.760),
}
#: the paper's table 5 (force half), the same layout
PAPER = {kind: tuple(paper.TABLE5[k][i] for k in ("r2", "pw95ci_percent", "mad", "rmsd", "msad"))
         for i, kind in enumerate(("constant", "elliptic"))}


def test_paper_table5_is_what_the_docs_quote():
    assert PAPER == {"constant": (0.923, 66.7, 0.354, 0.480, 3.122),
                     "elliptic": (0.924, 55.6, 0.356, 0.438, 3.065)}


def _scores(kind, **overrides):
    p = defaults()
    p.update(overrides)
    m = build_models(p, kinds=(kind,))[kind]
    pred = m.net_traction(TABLE2[:, 0] / 100) / 1e3
    return metrics.goodness_of_fit(pred, TABLE2[:, 1], TABLE2[:, 2], 9)


@pytest.mark.parametrize("kind", ["constant", "elliptic"])
def test_table5_net_traction(kind):
    g = _scores(kind)
    assert g.r2 >= 0.90
    assert g.mad <= 0.45
    assert g.rmsd <= 0.55
    # regression pin: this code's values, not the paper's
    r2, pw, mad, rmsd, msad = REGRESSION_PIN[kind]
    assert g.r2 == pytest.approx(r2, abs=0.0005)
    assert g.pw95ci_percent == pytest.approx(pw, abs=0.1)
    assert g.mad == pytest.approx(mad, abs=0.0005)
    assert g.rmsd == pytest.approx(rmsd, abs=0.0005)
    assert g.msad == pytest.approx(msad, abs=0.0005)


@pytest.mark.parametrize("kind", ["constant", "elliptic"])
def test_table5_against_the_papers_numbers_as_documented(kind):
    """docs/model.md: r2 0.918 against the paper's 0.923 / 0.924; "MAD, RMSD and MSAD are
    all better than the paper's"; Pw95CI 55.6 / 33.3 % against 66.7 / 55.6 %.  Each measure
    is recomputed by hand here from table 2 and the model's predictions."""
    g = _scores(kind)
    m = build_models(defaults(), kinds=(kind,))[kind].net_traction(TABLE2[:, 0] / 100) / 1e3
    dev = np.abs(m - TABLE2[:, 1])
    assert g.msad == pytest.approx(np.mean(dev / TABLE2[:, 2]), rel=1e-12)
    half = 2.306004135 * TABLE2[:, 2]                     # t(0.975, 8) SE
    assert g.pw95ci_percent == pytest.approx(100 * np.mean(dev <= half))
    p_r2, p_pw, p_mad, p_rmsd, p_msad = PAPER[kind]
    assert 0 < p_r2 - g.r2 < 0.01
    assert g.mad < p_mad and g.rmsd < p_rmsd and g.msad < p_msad
    assert g.pw95ci_percent < p_pw


def test_table5_elliptic_predicts_more_traction():
    # fig. 6: the elliptic model predicts higher traction at every slip
    models = build_models(defaults())
    s = np.linspace(0.05, 0.5, 46)  # below ~3 % slip F_t < R_r and both efficiencies are 0
    assert np.all(models["elliptic"].net_traction(s) > models["constant"].net_traction(s))
    assert np.all(models["elliptic"].efficiency(s) > models["constant"].efficiency(s))


def test_table5_interpretations_documented_scores():
    """The switchable readings score as docs/model.md says (r2, MAD kN)."""
    expect = {
        ("constant", "model.shear", "patch_integral"): (0.910, 0.589),
        ("elliptic", "model.shear", "patch_integral"): (0.910, 0.424),
        ("constant", "model.balance", "load"): (0.923, 0.531),
        ("elliptic", "model.balance", "load"): (0.924, 0.439),
        ("constant", "model.tau_max", "mohr_coulomb"): (0.920, 1.717),
        ("elliptic", "model.tau_max", "mohr_coulomb"): (0.919, 1.900),
        ("constant", "model.constant_volume", "ellipse"): (0.919, 0.300),
    }
    for (kind, name, value), (r2, mad) in expect.items():
        g = _scores(kind, **{name: value})
        assert g.r2 == pytest.approx(r2, abs=0.0006), (kind, name, value)
        assert g.mad == pytest.approx(mad, abs=0.0006), (kind, name, value)
