"""The VP dynamics, Eqs. (53)-(58): the dynamic system (:mod:`.system`, :mod:`.planar`,
:mod:`.kinematics`, with the twist's bias terms :mod:`.twist_bias`), the integrators
(:mod:`.integrators`, :mod:`.newmark_scheme`, :mod:`.integrator_registry`, :mod:`.drivers`), the
time response (:mod:`.simulation`, its start :mod:`.start`, :mod:`.energy`, :mod:`.result`) and its
spectrum (:mod:`.spectrum`), and the linearised modes (:mod:`.modes`, :mod:`.linearisation`,
:mod:`.modes_twist`)."""
