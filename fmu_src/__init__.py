"""pythonfmu slave scripts: thin FMI wrappers over plant/ and controller/ (built by hydraulic_vsc.build)."""
