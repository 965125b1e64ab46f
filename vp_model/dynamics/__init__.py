"""The VP dynamics, Eqs. (53)-(58): the dynamic system (:mod:`.system`, :mod:`.planar`,
:mod:`.kinematics`), the integrators (:mod:`.integrators`, :mod:`.newmark_scheme`,
:mod:`.integrator_registry`, :mod:`.drivers`), the time response (:mod:`.simulation`,
:mod:`.energy`, :mod:`.result`) and its spectrum (:mod:`.spectrum`), and the linearised modes
(:mod:`.modes`)."""
