"""Tests of ssmr_cli.plotting."""
