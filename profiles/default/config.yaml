# Auto-loaded workflow profile (keep minimal: --workflow-profile selects a cluster one).
# Recordings and tables are a few MB; checksums above the 1 MB default make a mere touch
# (git checkout, copying a folder) not re-run anything whose content did not change.
max-checksum-file-size: 1GB
printshellcmds: true
keep-going: true
# Snakemake re-plans every <timespan> while jobs run (and whenever one ends); each pass
# stats the inputs of every waiting job, about 0.2 s of CPU here. Its default, 100/1s,
# cost the default run about 18 % of a core (py-spy on the workflow's process); 10 s
# between passes keeps job starts immediate (a job's end triggers a pass) and costs at
# most 10 s at the end of a run (the timer must run out).
max-jobs-per-timespan: "100/10s"
