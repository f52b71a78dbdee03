"""Fidelity of the paper's printed numbers (issue 16): what its program computed, and which
printed values no solution can meet.

Every test recomputes its claim from numbers printed in the paper (tables 1, 3, 4 and the
program screen of fig. 4), kept below as constants. Nothing here imports the model: these
tests are about the paper, so that docs/model.md can say which residuals are the model's
and which are the paper's. Only math, numpy and pytest are used.

Print precision:
* Table 4 is typeset; a value printed with d decimals lies in [v - 0.5e-d, v + 0.5e-d).
* Fig. 4 is a QuickBASIC screen. PRINT shows a single-precision number with up to 7
  significant digits and drops trailing zeros, so "1.70003" is 1.700030 and every screen
  value is known to half a unit of its 7th significant digit (``qb_half_unit``).
* The program computed in single precision (float32). Where a recomputation in float64
  is compared with a screen value, the tolerance adds a few float32 ulps of the operands
  that the program's formula cancels (``np.spacing(np.float32(x))``).
"""
import math

import numpy as np
import pytest

F32 = np.float32

# --- table 1 (driving wheel) --------------------------------------------------------------
G_KN = 11.75                 # load on the driving tyre [kN]
OUTER_DIAMETER = 1.58        # exterior diameter d_i + 2 h [m]
R0 = OUTER_DIAMETER / 2      # 0.79 m, also printed as ".79" on fig. 4's second line
SECTION_HEIGHT = 0.307       # h [m]

# --- table 3 (soil) -----------------------------------------------------------------------
COHESION = 25.0              # c [kPa]
FRICTION_DEG = 32.0          # gamma [deg]
N_EXP = 1.3                  # n of p = k z^n
SUPER_ELLIPSE_K = 3.5        # super-ellipse exponent (text above table 4)

# --- table 4 (model results), columns (constant, elliptic) --------------------------------
T4_LC = (0.533, 0.531)       # l_c [m], 3 decimals
T4_LW = (0.300, 0.319)       # l_w [m], 3 decimals; 0.300 is also the contact width b
T4_ZP = 0.02                 # z_p [m], an input (fig. 4 shows z_p as a set value)
T4_ZC = 0.027                # z_c [m], 3 decimals, both columns
T4_AREA = (0.145, 0.154)     # A [m^2], 3 decimals
T4_RD = (1.400, 1.371)       # r_d [m], 3 decimals
T4_BETA = (10.916, 11.19)    # beta [deg], 3 and 2 decimals
T4_TAU = (53.3, 52.01)       # tau_max [kPa], 1 and 2 decimals

# --- fig. 4 (program screen; k = 105, z_p = 0.03, lug 0.025, elliptic model) --------------
F4_LINE1 = (143796, 39.69615, 37.8305)               # first screen line, unlabelled
F4_LINE2 = ("0.5819961", "1.70003", "0.79", 2.554772e-02)   # second line, unlabelled
F4_LC = 0.5819961            # "Lungime pata, lc"
F4_LW = 0.3283252            # "Latime pata, lw"
F4_ZC = 0.026358             # "Adincime patrundere, zc"
F4_LUG = 0.025               # "Inaltime proeminente"
F4_RD = 1.70003              # "Raza dinamica, rd"
F4_ZP_SET = 0.03             # "Deformare pneu, zp: .03 3.045717E-02" (set value ...)
F4_ZP_CALC = 3.045717e-02    # (... and the recomputed one)
F4_QP = 27000.0              # "Rigiditate volumica pneu" [kN/m^3]
F4_LUG_PRESSURE = 370.148    # "Presiune proeminente" [kPa]
F4_BAND_PRESSURE = 7.833548  # "Presiune banda rulare" [kPa]
F4_BETA = 9.860985           # "Beta" [deg]
F4_AREA = 0.1739624          # "Aria" [m^2]
F4_TAU = 49.63505            # "Tens. tang. max." [kPa]

# not printed directly: k of the fig. 4 run, 105 kPa/cm^n, follows from the lug pressure
# (test_fig4_lug_pressure_is_k105_times_printed_sinkage); b = 0.300 m is table 4's l_w.
F4_K = 105.0
CONTACT_WIDTH = 0.300


def table_interval(value, decimals):
    """[lo, hi) of the numbers that round to ``value`` at ``decimals`` decimals."""
    half = 0.5 * 10.0 ** -decimals
    return value - half, value + half


def qb_half_unit(x):
    """Half a unit of the 7th significant digit: the precision of a QuickBASIC PRINT."""
    return 0.5 * 10.0 ** (math.floor(math.log10(abs(x))) - 6)


def qb(x):
    """A float32 value as QuickBASIC prints it (7 significant digits, no trailing zeros)."""
    return "%.7g" % float(F32(x))


def ulp32(x):
    return float(np.spacing(F32(abs(x))))


def f32_steps(start, count, step=0.001):
    """``start`` plus ``step`` added ``count`` times, every sum rounded to float32."""
    s = F32(start)
    for _ in range(count):
        s = F32(s + F32(step))
    return s


def deg_314(rad):
    """Degrees as the paper's program converts them: 180 / 3.14."""
    return rad * 180.0 / 3.14


# ------------------------------------------------------------------------------------------
# eq. (1): l_c = 2 r_d sin(beta) -- table 4 is not self-consistent
# ------------------------------------------------------------------------------------------

def test_table4_constant_column_violates_eq1_for_every_rounding():
    rd_lo, rd_hi = table_interval(T4_RD[0], 3)       # [1.3995, 1.4005)
    b_lo, b_hi = table_interval(T4_BETA[0], 3)       # [10.9155, 10.9165) deg
    lc_lo, _ = table_interval(T4_LC[0], 3)           # l_c >= 0.5325
    # 2 r_d sin(beta) increases with r_d and with beta (0 < beta < 90 deg): the supremum is
    # at the upper corner; the dense grid checks that no interior point exceeds it.
    sup = 2 * rd_hi * math.sin(math.radians(b_hi))
    rd = np.linspace(rd_lo, rd_hi, 201)[:, None]
    beta = np.radians(np.linspace(b_lo, b_hi, 201))[None, :]
    assert (2 * rd * np.sin(beta)).max() <= sup
    assert sup == pytest.approx(0.530448, abs=1e-6)
    assert sup <= 0.5305                             # the bound
    assert lc_lo - sup > 0.002                       # 2 mm short of any l_c printed 0.533


def test_table4_constant_column_violates_eq1_also_with_pi_3_14():
    # if beta was printed as beta_rad * 180/3.14, the true angle is smaller: worse
    rd_hi = table_interval(T4_RD[0], 3)[1]
    b_hi = table_interval(T4_BETA[0], 3)[1]
    sup = 2 * rd_hi * math.sin(b_hi * 3.14 / 180)
    assert sup == pytest.approx(0.530183, abs=1e-6)
    assert sup < table_interval(T4_LC[0], 3)[0]


def test_table4_elliptic_column_violates_eq1_in_true_degrees():
    lc_lo, lc_hi = table_interval(T4_LC[1], 3)       # [0.5305, 0.5315)
    rd_lo, rd_hi = table_interval(T4_RD[1], 3)       # [1.3705, 1.3715)
    b_lo, _ = table_interval(T4_BETA[1], 2)          # beta printed 11.19 -> >= 11.185
    # asin(l_c / 2 r_d) increases with l_c and decreases with r_d: sup at (lc_hi, rd_lo)
    sup = math.degrees(math.asin(lc_hi / (2 * rd_lo)))
    assert sup == pytest.approx(11.1809, abs=1e-4)
    assert sup < b_lo                                # no rounding reaches 11.185 deg
    # the same in chord form: 2 r_d sin(beta) >= 0.53169 > any l_c printed 0.531
    inf_chord = 2 * rd_lo * math.sin(math.radians(b_lo))
    assert inf_chord > lc_hi


def test_table4_elliptic_column_fits_eq1_only_with_pi_3_14():
    lc_lo, lc_hi = table_interval(T4_LC[1], 3)
    rd_lo, _ = table_interval(T4_RD[1], 3)
    b_lo, _ = table_interval(T4_BETA[1], 2)
    sup = deg_314(math.asin(lc_hi / (2 * rd_lo)))
    assert sup == pytest.approx(11.1866, abs=1e-4)
    assert sup >= b_lo                               # consistent, at the corner only
    # the printed central values give 11.17 deg with either conversion, not 11.19
    central = math.asin(T4_LC[1] / (2 * T4_RD[1]))
    assert round(math.degrees(central), 2) == 11.17
    assert round(deg_314(central), 2) == 11.17


def test_table4_sinkage_exceeds_the_arc_sag_for_every_rounding():
    # eqs. (10) and (11) together give z_c = r_d (1 - cos beta); with table 4's own r_d and
    # beta that is at most 25.34 / 26.10 mm, but z_c is printed 0.027 (>= 26.5 mm)
    zc_lo = table_interval(T4_ZC, 3)[0]
    for col, decimals in ((0, 3), (1, 2)):
        rd_hi = table_interval(T4_RD[col], 3)[1]
        b_hi = table_interval(T4_BETA[col], decimals)[1]
        sup = rd_hi * (1 - math.cos(math.radians(b_hi)))   # increasing in both
        assert sup < zc_lo, col
    # eq. (10) with z_p = 0.02 (an input) and table 4's l_c: 26.31 / 25.95 mm, also short
    for col in (0, 1):
        lc_hi = table_interval(T4_LC[col], 3)[1]
        zc_eq10 = R0 - T4_ZP - R0 * math.cos(math.asin(lc_hi / (2 * R0)))
        assert zc_eq10 < zc_lo, col


def test_fig4_obeys_eq1():
    # with degrees read as 180/3.14, 2 r_d sin(beta) equals the screen's l_c to 7 digits
    beta = F4_BETA * 3.14 / 180
    chord = 2 * F4_RD * math.sin(beta)
    # tolerance: the print precision of r_d, beta and l_c propagated through eq. (1), plus
    # two float32 ulps of l_c for the program's own rounding
    tol = (2 * math.sin(beta) * qb_half_unit(F4_RD)
           + 2 * F4_RD * math.cos(beta) * qb_half_unit(F4_BETA) * 3.14 / 180
           + qb_half_unit(F4_LC) + 2 * ulp32(F4_LC))
    assert abs(chord - F4_LC) <= tol                 # residual 1.8e-8 m, tol 3.7e-7 m
    # with 180/pi the same numbers miss by 0.29 mm (790 tol): eq. (1) holds only with 3.14
    assert abs(2 * F4_RD * math.sin(math.radians(F4_BETA)) - F4_LC) > 100 * tol


# ------------------------------------------------------------------------------------------
# beta in degrees: 180 / 3.14
# ------------------------------------------------------------------------------------------

def test_fig4_beta_uses_pi_3_14():
    # beta = asin(l_c / 2 r_d) decreases with r_d and increases with l_c: bound it over the
    # print intervals of l_c and r_d, then add beta's own print precision and two float32
    # ulps of beta for the program's single-precision asin and multiply
    lc_lo, lc_hi = F4_LC - qb_half_unit(F4_LC), F4_LC + qb_half_unit(F4_LC)
    rd_lo, rd_hi = F4_RD - qb_half_unit(F4_RD), F4_RD + qb_half_unit(F4_RD)
    slack = qb_half_unit(F4_BETA) + 2 * ulp32(F4_BETA)

    def inside(convert):
        lo = convert(math.asin(lc_lo / (2 * rd_hi))) - slack
        hi = convert(math.asin(lc_hi / (2 * rd_lo))) + slack
        return lo <= F4_BETA <= hi

    assert inside(deg_314)                           # 9.8609853 deg
    assert not inside(math.degrees)                  # 9.8559862 deg, 0.005 deg off
    # the 3-decimal form, with l_c 0.582 and r_d 1.700
    assert round(deg_314(math.asin(0.582 / (2 * 1.700))), 3) == 9.861
    assert round(math.degrees(math.asin(0.582 / (2 * 1.700))), 3) == 9.856


# ------------------------------------------------------------------------------------------
# the 1-mm grid in single precision
# ------------------------------------------------------------------------------------------

def test_fig4_lc_is_a_float32_1mm_grid_point():
    # 0.001 added 582 times in float32 prints as the screen's l_c, digit for digit. (Any
    # start from 0 to 0.283 m on the 1-mm grid leaves the same rounding residue; a start
    # near l_c does not: 0.500 + 82 steps prints 0.5819989.)
    assert qb(f32_steps(0.0, 582)) == "%.7g" % F4_LC == F4_LINE2[0]
    assert qb(f32_steps(0.5, 82)) != "%.7g" % F4_LC
    # the exact value 0.582, or the sum in float64, would print 0.582
    assert "%.7g" % sum(0.001 for _ in range(582)) == "0.582"
    assert qb(f32_steps(0.0, 581)) != "%.7g" % F4_LC


def test_fig4_rd_is_r0_plus_float32_1mm_steps():
    # r_0 = 0.79 (table 1; ".79" on the screen's second line) plus 0.001 added 910 times.
    # The digits alone fix the step and the precision, not the start: any start from 0.757
    # to 1.067 m gives 1.70003, a scan from 0 gives 1.700023. The printed .79 fixes it.
    assert F4_LINE2[2] == "%.7g" % R0
    assert qb(f32_steps(R0, 910)) == "%.7g" % F4_RD == F4_LINE2[1]
    assert qb(f32_steps(0.0, 1700)) != "%.7g" % F4_RD
    assert "%.7g" % (R0 + 910 * 0.001) == "1.7"
    assert qb(f32_steps(R0, 909)) != "%.7g" % F4_RD


# ------------------------------------------------------------------------------------------
# eq. (2): the area as a 1-mm left sum
# ------------------------------------------------------------------------------------------

def _left_sum_area(lc, lw, k, dx, dtype):
    s = dtype(0)
    x = dtype(0)
    lc, lw, k, dx = dtype(lc), dtype(lw), dtype(k), dtype(dx)
    while x < lc / dtype(2):
        s = dtype(s + lw / dtype(2) * (dtype(1) - (dtype(2) * x / lc) ** k) ** (dtype(1) / k)
                  * dx)
        x = dtype(x + dx)
    return dtype(4) * s


def test_fig4_area_is_a_1mm_left_sum():
    # A = 4 sum (l_w/2)(1 - (2x/l_c)^3.5)^(1/3.5) 0.001 over x = 0, 0.001, ... < l_c/2
    a32 = _left_sum_area(F4_LC, F4_LW, SUPER_ELLIPSE_K, 0.001, F32)
    assert qb(a32) == "%.7g" % F4_AREA               # float32, digit for digit
    a64 = float(_left_sum_area(F4_LC, F4_LW, SUPER_ELLIPSE_K, 0.001, np.float64))
    # tolerance for the float64 sum: A's print precision plus the effect of the print
    # precision of l_c and l_w (A is proportional to both)
    tol = (qb_half_unit(F4_AREA)
           + F4_AREA * (qb_half_unit(F4_LC) / F4_LC + qb_half_unit(F4_LW) / F4_LW))
    assert abs(a64 - F4_AREA) <= tol                 # 0.17396236, tol 9e-8
    # the exact super-ellipse area (gamma functions) is 0.1736896: 0.27 mm^2 x 1000 off
    g = math.gamma(1 + 1 / SUPER_ELLIPSE_K) ** 2 / math.gamma(1 + 2 / SUPER_ELLIPSE_K)
    exact = F4_LC * F4_LW * g
    assert exact == pytest.approx(0.1736896, abs=1e-7)
    assert abs(exact - F4_AREA) > 1000 * tol


def test_table4_areas_do_not_decide_the_area_formula():
    # table 4's 3 decimals cannot tell the two area formulas apart: over the rounding box
    # of l_c and l_w both the exact area and the 1-mm left sum reach the printed interval.
    # With the central values the left sum gives 0.146 for the constant column, so there
    # table 4 sits in the lower part of the box if it used the left sum.
    g = math.gamma(1 + 1 / SUPER_ELLIPSE_K) ** 2 / math.gamma(1 + 2 / SUPER_ELLIPSE_K)
    for col in (0, 1):
        lc_lo, lc_hi = table_interval(T4_LC[col], 3)
        lw_lo, lw_hi = table_interval(T4_LW[col], 3)
        a_lo, a_hi = table_interval(T4_AREA[col], 3)
        for area in (lambda lc, lw: lc * lw * g,
                     lambda lc, lw: float(_left_sum_area(lc, lw, SUPER_ELLIPSE_K, 0.001,
                                                         np.float64))):
            lo, hi = area(lc_lo, lw_lo), area(lc_hi, lw_hi)   # increasing in both
            assert lo < a_hi and hi > a_lo, col
    left_central = float(_left_sum_area(T4_LC[0], T4_LW[0], SUPER_ELLIPSE_K, 0.001,
                                        np.float64))
    assert round(left_central, 3) == 0.146
    assert round(T4_LC[0] * T4_LW[0] * g, 3) == T4_AREA[0]


# ------------------------------------------------------------------------------------------
# eqs. (10), (11) and eq. (3) on the fig. 4 screen
# ------------------------------------------------------------------------------------------

def _eq10(lc, zp):
    alpha = math.asin(lc / (2 * R0))
    return R0 - zp - R0 * math.cos(alpha)


def _eq11(lc, rd):
    alpha, beta = math.asin(lc / (2 * R0)), math.asin(lc / (2 * rd))
    return R0 * (1 - math.cos(alpha)) - rd * (1 - math.cos(beta))


def test_fig4_screen_line2_is_lc_rd_r0_and_eq10_sinkage():
    # line 2 = l_c, r_d, r_0 and eq. (10) with the SET z_p (0.03): 0.02554773
    assert F4_LINE2[0] == "%.7g" % F4_LC and F4_LINE2[1] == "%.7g" % F4_RD
    zc = _eq10(F4_LC, F4_ZP_SET)
    # tolerance: the 7th digit plus two float32 ulps of r_0, the operand eq. (10) cancels
    # (r_0 - z_p - r_0 cos(alpha) loses 1.5 digits); l_c's print precision adds 1e-8
    tol = qb_half_unit(F4_LINE2[3]) + 2 * ulp32(R0) + math.tan(math.asin(F4_LC / 1.58)) / 2 \
        * qb_half_unit(F4_LC)
    assert abs(zc - F4_LINE2[3]) <= tol              # residual 1.1e-8 m, tol 1.3e-7 m
    assert abs(_eq10(F4_LC, F4_ZP_CALC) - F4_LINE2[3]) > 1000 * tol


def test_fig4_computed_deflection_is_eq11():
    # "zp: .03 3.045717E-02": the second value is eq. (11) at the accepted l_c, r_d
    zp = _eq11(F4_LC, F4_RD)
    d_rd = F4_LC ** 2 / (8 * F4_RD ** 2)             # |d z_p / d r_d|, sagitta approximation
    tol = qb_half_unit(F4_ZP_CALC) + 2 * ulp32(R0) + d_rd * qb_half_unit(F4_RD)
    assert abs(zp - F4_ZP_CALC) <= tol               # residual 4e-9 m, tol 1.3e-7 m


def test_fig4_lug_pressure_is_k105_times_printed_sinkage():
    # p = k (100 z_c)^n with k = 105 kPa/cm^n and the printed z_c, in float32
    p32 = F32(F4_K) * (F32(100) * F32(F4_ZC)) ** F32(N_EXP)
    assert qb(p32) == "%.7g" % F4_LUG_PRESSURE


def test_fig4_band_pressure_is_single_precision():
    # p = k (100 (z_c - lug height))^n: in float32 it prints as the screen's 7.833548;
    # in float64 it is 7.833557, outside the 7th digit (the difference z_c - 0.025 loses
    # 1.3 digits, so the float32 rounding of z_c shows)
    p32 = F32(F4_K) * (F32(100) * (F32(F4_ZC) - F32(F4_LUG))) ** F32(N_EXP)
    assert abs(float(p32) - F4_BAND_PRESSURE) <= qb_half_unit(F4_BAND_PRESSURE) + ulp32(p32)
    p64 = F4_K * (100 * (F4_ZC - F4_LUG)) ** N_EXP
    assert abs(p64 - F4_BAND_PRESSURE) > 10 * qb_half_unit(F4_BAND_PRESSURE)


# ------------------------------------------------------------------------------------------
# open questions: what these tests pin is that they ARE open (a reconstruction that closes
# one should replace its test)
# ------------------------------------------------------------------------------------------

def test_open_fig4_sinkage_matches_no_formula():
    # the screen's z_c (0.026358) is used in its pressures (tests above) but no formula of
    # the paper gives it from the screen's own l_c, r_d, z_p; every candidate is > 0.8 mm
    # off, against a print precision of 5e-9 m
    beta = math.asin(F4_LC / (2 * F4_RD))
    candidates = {
        "eq10, set z_p": _eq10(F4_LC, F4_ZP_SET),                  # 0.0255477
        "eq10, computed z_p": _eq10(F4_LC, F4_ZP_CALC),            # 0.0250906
        "r_d (1 - cos beta)": F4_RD * (1 - math.cos(beta)),        # 0.0250906
        "r_d (1 - cos beta), beta via 3.14 and back via pi":
            F4_RD * (1 - math.cos(math.radians(deg_314(beta)))),   # 0.0251160
        "sagitta l_c^2 / 8 r_d": F4_LC ** 2 / (8 * F4_RD),         # 0.0249054
    }
    assert candidates["eq10, set z_p"] == pytest.approx(0.025548, abs=1e-6)
    assert candidates["r_d (1 - cos beta)"] == pytest.approx(0.025091, abs=1e-6)
    for name, zc in candidates.items():
        assert F4_ZC - zc > 0.0008, name


def _soil_reaction_kn(lc, rd, lw, k, n, ke, nodes=96):
    """eq. (4) left side, int p b(phi) r_d cos(beta - phi) dphi [kN], Gauss-Legendre."""
    beta = math.asin(lc / (2 * rd))
    x, w = np.polynomial.legendre.leggauss(nodes)
    th = beta * x                                    # theta = phi - beta in (-beta, beta)
    z = rd * (np.cos(th) - math.cos(beta))
    u = np.minimum(np.abs(np.sin(th)) / math.sin(beta), 1.0)
    b = lw * (1 - u ** ke) ** (1 / ke)
    return beta * float(np.sum(w * k * (100 * np.maximum(z, 0)) ** n * b * rd * np.cos(th)))


def test_open_fig4_first_line_is_not_reproduced_by_eq4_and_eq8():
    # read as (counter, soil reaction S [kN], q_p dV_p [kN]), line 1 is near eq. (4) and
    # eq. (8) at the screen's point, but 0.26 % and 0.35 % off: far more than the print
    # precision (1e-7 relative) or the quadrature error (< 1e-9 relative)
    s = _soil_reaction_kn(F4_LC, F4_RD, F4_LW, F4_K, N_EXP, SUPER_ELLIPSE_K)
    alpha, beta = math.asin(F4_LC / (2 * R0)), math.asin(F4_LC / (2 * F4_RD))
    h, b = SECTION_HEIGHT, CONTACT_WIDTH
    q = F4_QP * 0.5 * math.pi * (alpha * R0 * b * h - beta * F4_RD * F4_LW * (h - F4_ZP_CALC))
    assert s == pytest.approx(39.798, abs=1e-3)
    assert q == pytest.approx(37.962, abs=1e-3)
    for got, printed in ((s, F4_LINE1[1]), (q, F4_LINE1[2])):
        assert 0.001 < got / printed - 1 < 0.01
    # the printed pair is 4.9 % out of balance: the accepted point is not a root
    assert F4_LINE1[1] / F4_LINE1[2] == pytest.approx(1.0493, abs=1e-4)


def test_open_tau_max_mohr_coulomb_with_mean_pressure_is_far_from_printed():
    # eq. (12) with p = G / A and the printed areas: 75.6, 72.7, 67.2 kPa against the
    # printed 53.3, 52.01, 49.635: no derivation without a fitted constant reproduces them
    tan_g = math.tan(math.radians(FRICTION_DEG))
    cases = ((T4_AREA[0], T4_TAU[0], 75.6), (T4_AREA[1], T4_TAU[1], 72.7),
             (F4_AREA, F4_TAU, 67.2))
    for area, printed, expected in cases:
        tau = COHESION + G_KN / area * tan_g
        assert tau == pytest.approx(expected, abs=0.05)
        assert tau - printed > 14.0
