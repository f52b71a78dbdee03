"""Field maps from runs with GNSS position (``tire-traction map``, docs/field.md).

    from tire_traction.field import build_field_map, has_position
    fmap = build_field_map(["bags/field_zones"], params, cell_m=25.0)
    fmap.cells            # [Cell]: samples, slip_mean, measured/predicted net traction, soil
    fmap.geojson()        # RFC 7946 FeatureCollection (dict)
    fmap.write("out/")    # map.geojson, map.png, map.mcap

``params``: the node / model parameters as the commands load them (``position_topic``,
``ground_speed_topic``, ``map.parameters``, the model); :class:`FieldError` when a bag has
no position topic (its message names the bag and the topics it has) or its position never
has a fix.
"""
from ..errors import FieldError
from .fieldmap import (DEFAULT_MAP_PARAMETERS, BagSummary, Cell, FieldMap, SoilValue,
                       build_field_map, has_position, map_parameters)
from .grid import Grid, utm_epsg

__all__ = ["FieldError", "FieldMap", "Cell", "SoilValue", "BagSummary", "Grid",
           "build_field_map", "has_position", "map_parameters", "utm_epsg",
           "DEFAULT_MAP_PARAMETERS"]
