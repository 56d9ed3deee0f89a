"""Measurements printed by ``tssw bench NAME``; each module has add_arguments and run."""
