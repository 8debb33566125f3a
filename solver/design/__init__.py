"""Experimental designs: central composite, Box-Behnken and full factorials.

``build_design(study)`` turns a study into its runs (coded and actual units, blocks, point
types, a seeded run order); ``design_quality`` says how well a design supports a model;
``write_runsheet`` writes the CSV a user fills in and feeds back to ``read_results``.
"""

from solver.design.build import base_points, build_design, coded_extent
from solver.design.coding import to_actual, to_coded
from solver.design.matrix import DesignMatrix
from solver.design.points import PointType
from solver.design.quality import (
    DesignQuality,
    Region,
    design_quality,
    quality_region,
    scaled_prediction_variance,
    study_design_quality,
)
from solver.design.runsheet import runsheet_columns, runsheet_rows, write_runsheet

__all__ = [
    "DesignMatrix",
    "DesignQuality",
    "PointType",
    "Region",
    "base_points",
    "build_design",
    "coded_extent",
    "design_quality",
    "quality_region",
    "runsheet_columns",
    "runsheet_rows",
    "scaled_prediction_variance",
    "study_design_quality",
    "to_actual",
    "to_coded",
    "write_runsheet",
]
