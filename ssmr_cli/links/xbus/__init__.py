"""Xsens MTi Xbus link: codec (both directions) and client."""
