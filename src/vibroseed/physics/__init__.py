"""Closed forms and analyses that need no engine: contact theory, the single-seed impact
oscillator, the bed's metrics (paper eqs. 2–4) and regime, statistics (Wilson intervals)."""
