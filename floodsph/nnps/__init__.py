"""Neighbour search: Numba cell-linked list with a counting sort, and a brute-force reference."""
