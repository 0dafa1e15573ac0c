"""Grains: where they come from, what they measure, and how to clone them (thesis Chapters 3-4).

Sources of grain level sets
    labels.py          segmented images / voxel volumes -> one level set per label
    scan.py            the CT pipeline on synthetic data: touching grains -> scan -> labels
    synthetic.py       synthetic parents (rounded convex fragments), chart shapes of given S and R
Morphology
    surface.py         the surface, volume, area, principal frame and dimensions, aspect ratio
    enclosing_ball.py  exact minimal enclosing circle / sphere
    radii.py           inscribed and circumscribed radii, sphericity, radius field
    corners.py         corners, roundness (Cho et al.), regularity
    radial_mesh.py     the directions of a radius field
    descriptors.py     every descriptor at once (describe), descriptor tables
Cloning
    knobs.py           CloningKnobs (the thesis' seven knobs and further settings)
    dna.py             the parents' morphological DNA
    sampling.py        the random draws (histogram, smoothed and kernel bootstraps, balanced picks)
    radial_levelset.py a radius field -> signed-distance level set
    polish.py          roundness matching by Laplacian polishing
    pca.py             method "pca": joint sampling of radius fields (models v1, v2, v3)
    cloning.py         CloneSet and clone() (method "thesis" and the driver of both)
    selection.py       select_clones: the clones that go into a packing
    report.py          the mutation report, radius-field spectra
    plots.py           histograms and galleries
    library.py         clone libraries: versioned .npz files of templates and descriptors

Measured accuracies and the cloning's errors: docs/morphology.md.
"""

from .cloning import CloneSet, clone
from .corners import (
    MIN_EXCESS_DEFAULT,
    SMOOTHING_DEFAULT,
    TOLERANCE_DEFAULT,
    Corners,
    CornerSettings,
    corners,
    regularity,
    roundness,
)
from .descriptors import SCALARS, Descriptors, describe, describe_many, descriptor_table
from .dna import MorphologicalDNA, extract_dna
from .enclosing_ball import min_enclosing_ball
from .knobs import INTERPOLATIONS, METHODS, PCA_MODELS, PCA_VARIANCE_DEFAULT, CloningKnobs
from .labels import load_labels, mask_to_levelset, read_labels
from .library import FORMAT, VERSION, CloneLibrary, is_library, load_library, save_clones, save_library
from .plots import plot_gallery, plot_histograms
from .polish import PolishResult, polish
from .radial_levelset import radial_levelset
from .radial_mesh import RadialMesh
from .radii import circumscribed_radius, inscribed_radius, radius_field, sphericity
from .report import REPORT_QUANTITIES, SPECTRUM_DEGREES, MutationReport, mutation_report, radius_spectrum
from .scan import segment_scan, synthetic_scan, touching_cluster
from .selection import select_clones
from .surface import (
    Surface,
    aspect_ratio,
    centroid,
    clear_cache,
    equivalent_diameter,
    principal_dimensions,
    principal_frame,
    surface,
    surface_area,
    volume,
    volume_surface_ratio,
)
from .synthetic import chart_shape, synthetic_parents

__all__ = [
    "FORMAT",
    "INTERPOLATIONS",
    "METHODS",
    "MIN_EXCESS_DEFAULT",
    "PCA_MODELS",
    "PCA_VARIANCE_DEFAULT",
    "REPORT_QUANTITIES",
    "SCALARS",
    "SMOOTHING_DEFAULT",
    "SPECTRUM_DEGREES",
    "TOLERANCE_DEFAULT",
    "VERSION",
    "CloneLibrary",
    "CloneSet",
    "CloningKnobs",
    "CornerSettings",
    "Corners",
    "Descriptors",
    "MorphologicalDNA",
    "MutationReport",
    "PolishResult",
    "RadialMesh",
    "Surface",
    "aspect_ratio",
    "centroid",
    "chart_shape",
    "circumscribed_radius",
    "clear_cache",
    "clone",
    "corners",
    "describe",
    "describe_many",
    "descriptor_table",
    "equivalent_diameter",
    "extract_dna",
    "inscribed_radius",
    "is_library",
    "load_labels",
    "load_library",
    "mask_to_levelset",
    "min_enclosing_ball",
    "mutation_report",
    "plot_gallery",
    "plot_histograms",
    "polish",
    "principal_dimensions",
    "principal_frame",
    "radial_levelset",
    "radius_field",
    "radius_spectrum",
    "read_labels",
    "regularity",
    "roundness",
    "save_clones",
    "save_library",
    "segment_scan",
    "select_clones",
    "sphericity",
    "surface",
    "surface_area",
    "synthetic_parents",
    "synthetic_scan",
    "touching_cluster",
    "volume",
    "volume_surface_ratio",
]
