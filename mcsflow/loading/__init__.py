"""Loading protocols: the uniaxial compression test of section 4 of the paper."""
