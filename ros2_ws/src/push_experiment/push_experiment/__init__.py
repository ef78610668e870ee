"""The simulation study of Danielczuk et al. (CASE 2018): dataset, rollouts, analysis, CLI."""
