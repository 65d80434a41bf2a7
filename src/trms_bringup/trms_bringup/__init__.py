"""Scenario loading, graph launcher, in-process engine and the trms command line."""
