"""MCAP recording, bag replay, metrics, reports and plots for TRMS runs."""
