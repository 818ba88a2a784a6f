"""mol_env package."""
