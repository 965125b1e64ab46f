"""The VP statics: the two-step Newton solve of Sec. 6.1 (:mod:`.solve`) and the paper-literal
transcription of its algorithm (:mod:`.literal`, the benchmark baseline)."""
