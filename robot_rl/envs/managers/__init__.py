"""Managers of a ``ManagerBasedRLEnv``: each owns one kind of term and runs them in batch."""
