"""Crank-angle-resolved cylinder: kinematics, gas properties, burn laws, closed cycle."""
