"""racingline in TORCS, the open racing simulator: its setup (`install`), headless races
(`run`), its tracks (`tracks`) and cars (`car`) as racingline's, and races of racingline's robot
against TORCS's robots (`race`). The robot itself is C++ in `robot/`, with its own Makefile."""
