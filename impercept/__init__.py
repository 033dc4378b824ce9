"""impercept: a robot's perception of the impedance its environment imposes on it.

Pipeline: read -> kinematics -> estimate -> segment -> report, with the CLI on top.

    >>> import impercept
    >>> result = impercept.estimate(time_s, p_r_m, f_N, impercept.Params(Kv=700.0))
    >>> result.K[:, 2, 2]          # K_zz per sample [N/m]
    >>> result.detections.t_change_s
"""

from impercept.errors import EstimationError, ImperceptError, InputError, OutputError, ParameterError
from impercept.estimate import Detections, EstimationResult, ImpedanceEstimator, estimate
from impercept.params import Params
from impercept.version import __version__

__all__ = [
    "Detections",
    "EstimationError",
    "EstimationResult",
    "ImpedanceEstimator",
    "ImperceptError",
    "InputError",
    "OutputError",
    "ParameterError",
    "Params",
    "__version__",
    "estimate",
]
