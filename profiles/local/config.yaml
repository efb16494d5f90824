# One machine: `snakemake --workflow-profile profiles/local` (what profiles/default does, with
# the core count and a default for rules that declare no resources).
cores: 2
max-checksum-file-size: 1GB
printshellcmds: true
keep-going: true
default-resources:
  mem_mb: 1000
  runtime: 30
