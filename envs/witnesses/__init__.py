"""Witnesses: for each scenario id, an action that meets its success rule, and how it was found."""
