"""User interface: property groups, operators and panels. Thin: they call adapters."""
