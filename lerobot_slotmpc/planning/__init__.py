"""Planning in slot space: matching, objectives, gradient-based MPC and MPPI. No simulator, no I/O."""

from .planner import Planner
