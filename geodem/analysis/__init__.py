"""Evaluation: packing statistics, stress-strain metrics, statistics of strength."""
