"""What every TRMS node shares (see the modules' docstrings)."""
