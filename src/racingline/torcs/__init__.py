"""racingline in TORCS, the open racing simulator: its setup (`install`), headless races
(`run`), its tracks (`tracks`) and cars (`car`) as racingline's, the speeds over the road's
heights (`elevation`), racingline's plan for a car (`plan`), its calibration by test races
(`calibration`), races of racingline's robot against TORCS's robots (`race`), alone or in
one race with a field of them (`field`). The robot itself is C++ in `robot/`, with its own
Makefile."""
