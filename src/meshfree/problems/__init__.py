"""The paper's problems, each with its setup, exact or reference data and analysis."""
