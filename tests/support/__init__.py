"""Seeded test support for the tracker: a NumPy scene generator and a NumPy/SciPy reference UKF."""
