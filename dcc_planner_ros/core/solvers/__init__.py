"""The solvers built from a problem: the compiled NLP, Ipopt and its run control, the stage-form solvers."""
