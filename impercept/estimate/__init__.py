"""Estimate: the paper's on-line weighted least squares, eq. (1)-(33), as pure array code."""

from impercept.estimate.estimator import ImpedanceEstimator, estimate
from impercept.estimate.result import Detections, EstimationResult

__all__ = ["Detections", "EstimationResult", "ImpedanceEstimator", "estimate"]
