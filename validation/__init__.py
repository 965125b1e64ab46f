"""Cross-validation harness: cases, metrics, studies, plots, renders, report and CLI.

The face (imported on first use, so ``import validation`` stays light)::

    from validation import get_model, MODELS, STATIC_CASES, build_report
"""

from __future__ import annotations

import importlib

_FACE = {
    "MODELS": "validation.registry",
    "ModelSpec": "validation.registry",
    "get_model": "validation.registry",
    "register_model": "validation.registry",
    "model_names": "validation.registry",
    "STATIC_CASES": "validation.cases",
    "DYNAMIC_CASES": "validation.cases",
    "PUBLISHED": "validation.cases",
    "get_case": "validation.cases",
    "PAPER_MU_ESTIMATE": "validation.cases",
    "STUDIES": "validation.studies",
    "Context": "validation.studies",
    "run_study": "validation.studies",
    "build_report": "validation.report",
    "position_errors": "validation.metrics",
    "fit_convergence": "validation.metrics",
}

__all__ = sorted(_FACE)


def __getattr__(name: str):
    if name in _FACE:
        return getattr(importlib.import_module(_FACE[name]), name)
    raise AttributeError(f"module 'validation' has no attribute {name!r}")
