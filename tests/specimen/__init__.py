"""Tests of specimen genesis (issue 4)."""
