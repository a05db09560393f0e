"""Bench captures of real drives: reading them, their metrics, replaying them on a scenario and
fitting a scenario's plant values to a steady sweep."""
