"""Helpers for tests that start real processes and wait with deadlines (never fixed sleeps)."""
