"""A trained map for other simulators and neuromorphic chips: export to NIR and back (docs/export.md).

- :mod:`.nir_export`: a LIF model's control network as a NIR graph, and its file with the sidecar beside it;
- :mod:`.sidecar`: what NIR cannot say (encoder, decoder, control period, refractory period, the model's record);
- :mod:`.nir_import`: a NIR file (dmsnn's or another tool's of the same shape) back into a model dmsnn servos;
- :mod:`.spyx_runner`: the exported file run by Spyx, an independent simulator, in dmsnn's servo loop.

The ``nir`` package is the ``export`` extra, Spyx the ``deploy`` extra; each is imported on first use.
"""

from .nir_export import approximations, export_nir, refuse_unexportable, to_nir
from .nir_import import read_nir_graph, read_nir_model
from .sidecar import sidecar_path

__all__ = [
    "approximations",
    "export_nir",
    "read_nir_graph",
    "read_nir_model",
    "refuse_unexportable",
    "sidecar_path",
    "to_nir",
]
