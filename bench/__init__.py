"""Benchmarks: each measures the project's code side by side with its reference
in one run and prints medians and ratios (``teleop-study bench ...``)."""
