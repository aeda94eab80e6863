"""Device emulators: the real protocols, bytes on a pseudo-terminal or UDP, driven by a
simulated or recorded performer, with fault injection. ``lucy-bridge emulate``."""
