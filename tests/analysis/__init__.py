"""Tests of ssmr_cli.analysis."""
