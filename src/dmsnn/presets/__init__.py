"""Shipped experiment configs (TOML data files)."""
