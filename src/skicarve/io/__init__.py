"""File input and output: skis (TOML/CSV), layups (TOML), bending tests (CSV)."""
