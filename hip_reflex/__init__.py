"""
Push-recovery reflex for a standing point-foot biped using hip torque only.

The top-level package exports the ROS-free reflex mathematics (paper
sections 3-4, docs/paper_notes.md); importing it pulls in numpy and scipy
only (no rclpy, pybullet or matplotlib).

"""

from hip_reflex.control.lqr import closed_loop_eigenvalues, design_lqr, lipfm_matrices, lqr_torque
from hip_reflex.errors import InvalidParameter, InvalidState, UnrecoverableDisturbance
from hip_reflex.model.lipfm import (advance_constant_torque, as_state, LipfmParams, LipfmState,
                                    propagate, stable_offset)
from hip_reflex.model.posture import posture_lambda, posture_sign, posture_t_min
from hip_reflex.model.table1 import classify_disturbance, Disturbance
from hip_reflex.planning.batch import BatchSolution, solve_primitives_batch
from hip_reflex.planning.limits import friction_peak, pitch_peak
from hip_reflex.planning.primitives import KINDS, Primitive
from hip_reflex.planning.solver import (default_max_duration, pratt_duration, solve_primitive,
                                        solve_universal, stb_duration, switch_fractions)

__all__ = [
    'BatchSolution', 'Disturbance', 'InvalidParameter', 'InvalidState', 'KINDS', 'LipfmParams',
    'LipfmState', 'Primitive', 'UnrecoverableDisturbance', 'advance_constant_torque', 'as_state',
    'classify_disturbance', 'closed_loop_eigenvalues', 'default_max_duration', 'design_lqr',
    'friction_peak', 'lipfm_matrices', 'lqr_torque', 'pitch_peak', 'posture_lambda',
    'posture_sign', 'posture_t_min', 'pratt_duration', 'propagate', 'solve_primitive',
    'solve_primitives_batch', 'solve_universal', 'stable_offset', 'stb_duration',
    'switch_fractions',
]
