"""The VP dynamics, Eqs. (53)-(58): the dynamic system (:mod:`.system`, :mod:`.planar`,
:mod:`.kinematics`), the integrators (:mod:`.integrators`, :mod:`.simulation`), the
linearised modes (:mod:`.modes`), the time response (:mod:`.result`) and its spectrum
(:mod:`.spectrum`)."""
