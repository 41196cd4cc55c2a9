"""What a run left behind, turned into figures and pictures: summary metrics, footprints, CoP, filmstrip."""
