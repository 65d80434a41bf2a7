"""URED differentiator and nonlinear observer for the TRMS."""
