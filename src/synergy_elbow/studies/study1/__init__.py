"""Study 1 (SPEC §6): the synergy-space LSTM grid on planar reaching, and its transfer."""
