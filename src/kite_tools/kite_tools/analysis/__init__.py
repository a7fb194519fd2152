"""Offline analysis of recorded runs: decoding, reports with plots (thesis Figures 10.24-10.32), bag
comparison, and the identification of the winch's constants (thesis Chapter 9)."""
