"""The stamp task (paper Fig. 10): a head camera and ArUco markers give θ_est, OLFC closes the loop to press a
stamp on paper. Modules: scene, vision, kinematics, estimation, targets, routine, imprint, learning_phase, cli."""
