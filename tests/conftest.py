"""Shared test setup: load facerender's golden-image pytest plugin for our own golden tests.

Once facerender is installed with its ``pytest11`` entry point the plugin loads by itself, and
registering it a second time would be an error, so it is only named here when that entry point is absent.
"""
from importlib.metadata import entry_points

if not any(ep.value.split(":")[0] == "facerender.pytest_plugin" for ep in entry_points(group="pytest11")):
    pytest_plugins = ["facerender.pytest_plugin"]
