"""Capture: drive a gonioreflectometer over a serial line and measure a material (Section 3).

Modules: `rig` (axes, kinematics, motion profiles), `zaber` and `grbl` (motion-controller
drivers), `light` (light source), `camera` (camera interface), `simulator` (a simulated
goniometer on a real pty), `planner` (move ordering), `journal` and `run` (resumable runs).
"""

__all__: list[str] = []
