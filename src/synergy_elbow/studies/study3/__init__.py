"""Study 3 (SPEC §8): 3D reaching with head orientation, P-, G- and G-AVG models,
fingertip evaluation, the amputee validation and the live path."""
