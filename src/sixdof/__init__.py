"""sixdof: a reference pipeline for 6-DOF object-tracking benchmarks (Garon et al., ECCV 2018)."""
import warnings

# Snakemake marks a finished directory() output with a .snakemake_timestamp file; zarr 3 warns
# about any file in a store it does not know. That one is expected.
warnings.filterwarnings("ignore", message=r"Object at \.snakemake_timestamp is not recognized")
