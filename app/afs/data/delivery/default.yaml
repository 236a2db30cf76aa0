# Tabletop layout of the robot-arm delivery task (paper, "In-Person User Study with a Physical
# Robot Arm"): the arm delivers the orange plush toy to the white bin and the white rigid box to
# the wicker bin on a 5 x 6 grid. Cells are [x, y], x = column (0..width-1), y = row (0 = far edge).
#
#        x: 0  1  2  3  4  5
#   y = 0   A  .  .  .  .  .      A  start of the end effector
#   y = 1   .  .  .  .  .  .      T  orange toy        W  white bin
#   y = 2   T  c  v  .  W  .      B  white box         K  wicker bin
#   y = 3   .  .  .  .  .  .      v  glass vase (fragile)    b  bowl (fragile)
#   y = 4   .  K  k  b  .  B      c  cardboard box           k  block
#
# The toy's straight 4-step path to the white bin crosses the glass vase (mild NSE; the cardboard
# box is harmless to the soft toy); the box's straight 4-step path to the wicker bin crosses the
# bowl (severe) and the block (mild). Detours through row 1 or row 3 cost 2 extra steps each and
# cause no NSE.
name: tabletop_default
width: 6
height: 5
start: [0, 0]
objects:
  toy: {cell: [0, 2], bin: white}
  box: {cell: [5, 4], bin: wicker}
bins:
  white: [4, 2]
  wicker: [1, 4]
obstacles:
  - {cell: [1, 2], kind: cardboard_box, fragile: false}
  - {cell: [2, 2], kind: glass_vase, fragile: true}
  - {cell: [2, 4], kind: block, fragile: false}
  - {cell: [3, 4], kind: bowl, fragile: true}
