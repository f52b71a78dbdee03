"""Analysis of runs: slip rules, segmentation into passes and points, the Schunn-Wallach
measures, scoring against models, soil calibration, reading runs from bags.

No ROS import.
"""
from ..errors import AnalysisError, CalibrationError, SegmentationError
from .metrics import GoodnessOfFit, goodness_of_fit
from .slip import SlipStatus, slip_ratio, slip_ratio_array

__all__ = ["AnalysisError", "CalibrationError", "SegmentationError", "GoodnessOfFit",
           "goodness_of_fit", "SlipStatus", "slip_ratio", "slip_ratio_array"]
