# The servos of the ALOHA's arms: one Dynamixel bus per arm (a U2D2 adapter, 1 Mbps,
# Protocol 2.0), IDs as Trossen ships them. A shadow is a second servo on the same joint,
# mounted mirrored: it gets its master's goal in the same packet, in its own frame.
# Check the labels on your arm's servos: a model listed wrong here is refused at open().
baud: 1000000
arms:
  vx300s:   # the ViperX 300 S followers ("puppets")
    waist: {id: 1, model: XM540-W270}
    shoulder: {id: 2, model: XM540-W270, shadow: 3}
    elbow: {id: 4, model: XM540-W270, shadow: 5}
    forearm_roll: {id: 6, model: XM540-W270}
    wrist_angle: {id: 7, model: XM540-W270}
    wrist_rotate: {id: 8, model: XM430-W350}
    gripper: {id: 9, model: XM430-W350}
  wx250s:   # the WidowX 250 S leaders ("masters"), moved by hand
    waist: {id: 1, model: XM430-W350}
    shoulder: {id: 2, model: XM430-W350, shadow: 3}
    elbow: {id: 4, model: XM430-W350, shadow: 5}
    forearm_roll: {id: 6, model: XM430-W350}
    wrist_angle: {id: 7, model: XM430-W350}
    wrist_rotate: {id: 8, model: XL430-W250}
    gripper: {id: 9, model: XL430-W250}
