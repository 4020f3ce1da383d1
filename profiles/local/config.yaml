# One machine: `snakemake --profile profiles/local`. Resources are enforced only when capped here.
cores: 2
resources:
  - gpu=0
  - mem_mb=20000
rerun-incomplete: true
keep-going: false
printshellcmds: true
