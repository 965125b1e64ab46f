"""The VP statics: the two-step Newton solve of Sec. 6.1 (:mod:`.solve`), the paper-literal
transcription of its algorithm (:mod:`.literal`, the benchmark baseline) and the checks behind a
static result's ``converged`` and ``warnings`` (:mod:`.checks`, both contact models)."""
