"""TRMS plant model (corrected seed model), safety supervisor and the plant simulator node."""
