"""What the loop is run for: the maneuvers, the paper's experiments, the validation matrix, the Monte
Carlo study and the identification of a vehicle from its logs."""
