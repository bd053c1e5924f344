# Provenance of pretrained_nominal.pt (PROVISIONAL: replaced at the end of the run)
evaluation:
  nominal_success: 0.80
