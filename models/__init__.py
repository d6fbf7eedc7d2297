"""The shipped models: package data of bridgecraft.models (see bridgecraft/shipped.py)."""
