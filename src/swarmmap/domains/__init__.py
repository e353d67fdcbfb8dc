"""Environments: the Domain type (:mod:`~swarmmap.domains.domain`), the built-in and generated
domains (:mod:`~swarmmap.domains.catalogue`, :mod:`~swarmmap.domains.generated`), and building one
from a scenario's ``[domain]`` table (:mod:`~swarmmap.domains.sources`)."""
from .catalogue import BUILTINS, GENERATORS, BuiltinSpec, builtin, generate, thesis_transmitters
from .domain import (Domain, Topology, Transmitter, from_bitmap, from_shapes, points_in_polygon,
                     segment_hits_rectangle, topology_of_occupancy)

__all__ = ["BUILTINS", "GENERATORS", "BuiltinSpec", "Domain", "Topology", "Transmitter", "builtin", "from_bitmap",
           "from_shapes", "generate", "points_in_polygon", "segment_hits_rectangle", "thesis_transmitters",
           "topology_of_occupancy"]
