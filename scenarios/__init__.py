"""Scenario files (JSON), shipped with the package."""
