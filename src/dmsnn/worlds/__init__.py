"""Worlds: where trials happen."""
