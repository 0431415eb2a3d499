"""PyTorch reference of the EmBERT model (DESIGN §3) and the tools around it."""
