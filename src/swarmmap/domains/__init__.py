"""Environments: the Domain type, the built-in and generated domains, and building one from a scenario's [domain]."""
