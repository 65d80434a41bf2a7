"""Reference generators and sliding-mode control laws (SMC, ISMC, TSMC) for the TRMS."""
