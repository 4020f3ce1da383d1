# Software of every rule, for `snakemake --sdm conda` (e.g. on a cluster without the project's
# .venv). The pins are requirements.txt's; scripts/setup.sh builds the same set into .venv.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../requirements.txt
      - -e ..
