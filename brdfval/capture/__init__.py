"""Capture: drive a gonioreflectometer over a serial line and measure a material (Section 3).

Modules: `rig` (axes, kinematics, motion profiles), `instrument` (errors, exclusive ports, line
reading), `zaber` and `grbl` (motion-controller drivers), `motion` (homing, limits, readback,
recovery), `light` (light sources), `camera` (camera interface), `planner` (move ordering),
`journal` and `run` (resumable runs), `calibration` and `assemble` (frames to a table), `sweeps`
(slices as continuous movements: the planner's estimate and what a run sweeps; Filip & Vavra
2014, Section 7: slices "can be recorded by continuous azimuthal movements of light and camera"),
`sim` (a simulated goniometer on real ptys).
"""

__all__: list[str] = []
