"""Benchmarks that print figures (run through `bridgecraft bench ...`)."""
