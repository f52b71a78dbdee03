"""The numbers the paper prints, transcribed once (units as printed).

Roşca, Cârlescu & Ţenu, *Comparative analysis of some tire deformation models used for the
prediction of traction characteristics*: table 2 (measured net traction), table 4 (model
outputs), table 5 (goodness of fit) and the program screen of fig. 4.  Tests, reports and the
bundled bag's synthesiser read them from here.
"""
from __future__ import annotations

__all__ = ["TABLE2", "TABLE4", "TABLE5", "FIG4", "N_MEASUREMENTS"]

#: table 2: (slip [%], mean net traction [kN], standard error [kN], 95 % CI half-width [kN])
TABLE2 = (
    (6, 1.8033, 0.095, 0.2179),
    (9, 2.3744, 0.116, 0.2684),
    (14, 3.1033, 0.082, 0.1891),
    (17, 3.3067, 0.121, 0.2797),
    (18, 3.6855, 0.116, 0.2680),
    (20, 4.3122, 0.175, 0.4029),
    (25, 4.6777, 0.087, 0.2003),
    (26, 4.7567, 0.114, 0.2636),
    (29, 5.8800, 0.141, 0.3249),
)

#: measurements behind each table 2 mean (n_i)
N_MEASUREMENTS = 9

#: table 4, (constant, elliptic)
TABLE4 = {
    "contact_length_m": (0.533, 0.531),
    "contact_width_m": (0.300, 0.319),
    "deflection_m": (0.02, 0.02),
    "sinkage_m": (0.027, 0.027),
    "contact_area_m2": (0.145, 0.154),
    "arc_radius_m": (1.400, 1.371),
    "centre_angle_deg": (10.916, 11.19),
    "tau_max_kpa": (53.3, 52.01),
}

#: table 5: (force constant, force elliptic, efficiency constant, efficiency elliptic);
#: MAD and RMSD in kN for force, [-] for efficiency
TABLE5 = {
    "r2": (0.923, 0.924, 0.186, 0.216),
    "pw95ci_percent": (66.7, 55.6, 55.6, 55.6),
    "mad": (0.354, 0.356, 0.058, 0.051),
    "rmsd": (0.480, 0.438, 0.0762, 0.0686),
    "msad": (3.122, 3.065, 5.225, 4.577),
}

#: the program screen of fig. 4 (another configuration than table 4: k = 105 kPa/cm^n,
#: z_p = 0.03 m, lug height 0.025 m, elliptic model)
FIG4 = {
    "contact_length_m": 0.5819961,
    "contact_width_m": 0.3283252,
    "sinkage_m": 0.026358,
    "lug_height_m": 0.025,
    "arc_radius_m": 1.70003,
    "deflection_set_m": 0.03,
    "deflection_computed_m": 0.03045717,
    "lug_pressure_kpa": 370.148,
    "band_pressure_kpa": 7.833548,
    "centre_angle_deg": 9.860985,
    "contact_area_m2": 0.1739624,
    "tau_max_kpa": 49.63505,
}
