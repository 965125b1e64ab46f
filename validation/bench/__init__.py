"""Benchmarks (not tests): ``python -m validation.bench NAME``; each prints medians and ratios."""
