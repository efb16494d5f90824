# Overlay: the synthetic cohort as it was before issue 27 item 5 made its reaches more human
# (up to session 17): every reach one near-straight minimum-jerk stroke, with shorter,
# more regular durations. The defaults (config.yaml) are calibrated on the reaching
# kinematics of the shipped UE_ADLdatabase; why each value: docs/cohort.md, "Against real
# people", "A more human cohort". Use this overlay to reproduce earlier results or to see
# what the calibration moved:
#   snakemake --configfile config.yaml config/cohort_minimum_jerk.yaml
# Only the keys that differ from config.yaml (its value in brackets); all are CohortConfig
# fields.
data:
  synthetic:
    # Fitts slope of the reach duration, s/bit [0.17]
    fitts_b_s_per_bit: 0.10
    # per-subject log-SD of the duration scale [0.22]
    speed_factor_sd: 0.15
    # trial-to-trial coefficient of variation of durations [0.05]
    duration_cv: 0.07
    # speed-profile skew: population mean, between-subject SD, trial SD [0.3, 0.2, 0.15]
    speed_skew_mean: 0.0
    speed_skew_subject_sd: 0.0
    speed_skew_trial_sd: 0.0
    # speed-profile peakedness: mean, between-subject SD, trial SD [0.1, 0.5, 0.4]
    speed_peakedness_mean: 0.0
    speed_peakedness_subject_sd: 0.0
    speed_peakedness_trial_sd: 0.0
    # trial-to-trial curvature SD, fraction of distance [0.03]
    curvature_trial_sd: 0.01
    # per-subject mean lift of the hand off the table in P1, fraction of distance [0.05, 0.30]
    table_lift_fraction: [0.03, 0.08]
    # trial-to-trial coefficient of variation of the P1 table lift [0.2]
    table_lift_cv: 0.3
    # no corrective sub-movement [0.05, 0.035, 0.03, 0.35]
    correction_undershoot_mean: 0.0
    correction_undershoot_sd: 0.0
    correction_lateral_sd: 0.0
    correction_duration_fraction: 0.3
