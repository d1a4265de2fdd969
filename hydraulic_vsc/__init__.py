"""Force control of an electro-hydraulic actuator by VSC, as FMI co-simulation: build, run, analyse."""
