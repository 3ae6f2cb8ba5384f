"""The applications on the core: the command line, the closed-loop walk, the demo, replay, the
benchmarks, the shipped plans' builder, the model check and the toy problem."""
