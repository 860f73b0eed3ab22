"""Tests of ssmr_cli.links."""
