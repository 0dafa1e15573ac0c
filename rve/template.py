"""Grain templates (placeholder: being written)."""
