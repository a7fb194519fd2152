"""Shared node plumbing for the kite winch packages (parameters, diagnostics, QoS, node main)."""
