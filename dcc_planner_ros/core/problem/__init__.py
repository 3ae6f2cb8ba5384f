"""The DCC optimal control problem (eqs. 23-76): its layout, its named rows and costs, its bounds; no solver."""
