"""The bag layer's error, at the bottom of its imports: :class:`BagError` (a
:class:`spacecraft_sim.errors.SpacecraftSimError`) for bad bags, bad topics and I/O failures."""
from spacecraft_sim.errors import BagError

__all__ = ['BagError']
