"""Coupling with a sewer network (issue 15): the SWMM model the manholes exchange water with."""
