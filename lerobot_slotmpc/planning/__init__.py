"""Planning in slot space: matching, objectives, gradient-based MPC and MPPI. No simulator, no I/O."""

from .imagination import decode_predicted_latents
from .planner import Planner
