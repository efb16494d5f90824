# Overlay: the synthetic cohort's reach variability calibrated on the reaching kinematics of
# the shipped UE_ADLdatabase (16 adults, forward and across reaches on a table), never on a
# study result. Why each value: docs/cohort.md, "Against real people", "A more human
# cohort". Use as
#   snakemake --configfile config.yaml config/cohort_human.yaml
# Only the keys that differ from config.yaml (its value in brackets); all are CohortConfig
# fields.
data:
  synthetic:
    # Fitts slope of the reach duration, s/bit [0.10]
    fitts_b_s_per_bit: 0.17
    # per-subject log-SD of the duration scale [0.15]
    speed_factor_sd: 0.22
    # trial-to-trial coefficient of variation of durations [0.07]
    duration_cv: 0.05
    # speed-profile skew (peak earlier): population mean, between-subject SD, trial SD [0, 0, 0]
    speed_skew_mean: 0.3
    speed_skew_subject_sd: 0.2
    speed_skew_trial_sd: 0.15
    # speed-profile peakedness (share of minimum snap): mean, between-subject SD, trial SD [0, 0, 0]
    speed_peakedness_mean: 0.1
    speed_peakedness_subject_sd: 0.5
    speed_peakedness_trial_sd: 0.4
    # trial-to-trial curvature SD, fraction of distance [0.01]
    curvature_trial_sd: 0.03
    # per-subject mean lift of the hand off the table in P1, fraction of distance [0.03, 0.08]
    table_lift_fraction: [0.05, 0.30]
    # trial-to-trial coefficient of variation of the P1 table lift [0.3]
    table_lift_cv: 0.2
    # the primary sub-movement's miss, fraction of distance: mean undershoot, its SD,
    # the SD across the path [0, 0, 0]; the correction takes the reach's last 35 % [0.3]
    correction_undershoot_mean: 0.05
    correction_undershoot_sd: 0.035
    correction_lateral_sd: 0.03
    correction_duration_fraction: 0.35
