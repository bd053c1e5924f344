# The ArUco markers on the table board (outside the rims), table frame: origin at the table
# centre, x towards the opponent, z up. Each lies axis-aligned, its image top towards +y.
# The simulator's camera draws the same (configs/sim/camera.yaml); measure them on a real table.
dictionary: DICT_4X4_50
marker_size: 0.12          # side including the black border [m]
markers:
  - {id: 0, center: [-0.85, 0.72], z: 0.0}
  - {id: 1, center: [0.85, 0.72], z: 0.0}
  - {id: 2, center: [0.85, -0.72], z: 0.0}
  - {id: 3, center: [-0.85, -0.72], z: 0.0}
