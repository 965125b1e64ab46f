"""Cross-validation harness: cases, metrics, studies, plots, renders, report and CLI."""
