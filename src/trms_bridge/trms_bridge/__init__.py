"""Hardware bridge for the physical TRMS: serial protocol, device emulator."""
