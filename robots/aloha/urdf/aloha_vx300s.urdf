<?xml version="1.0"?>
<!--
  Bimanual ALOHA: two Interbotix ViperX 300 6DOF (vx300s) arms facing each other across the table.

  Written for this project from the vendor's published vx300s kinematics (Interbotix
  interbotix_xsarm_descriptions, the maintained ROS 1 Noetic / ROS 2 description): link
  offsets, joint axes, joint limits and velocity limits. Kinematics only: the visuals are simple
  primitives, there are no inertias or meshes.

  Frames: "world" is the twin's world frame (table centre at y = 0.6). The left arm's base sits
  at x = -0.469, y = 0.5 facing +x; the right arm's at x = +0.469, y = 0.5, turned by pi, so the
  two face each other. Every joint frame has the vendor's orientation (rpy 0) so that link frames
  coincide with the vendor's (and with gym-aloha's MJCF bodies of the same name).

  Joint names: <side>_<vendor joint> for the six arm joints, <side>_gripper for the finger
  opening (the vendor's left_finger, metres), <side>_gripper_mirror for the other finger (the
  vendor's right_finger, a mimic with multiplier -1). The vendor's "gripper" joint (the motor
  horn, continuous) is left out: it moves nothing the kinematics needs.

  Note: the legacy ROS 1 description (interbotix_ros_arms) describes the same arm with the elbow
  frame turned by pi (so elbow and wrist_angle ranges appear mirrored: -92..101 and -130..107
  deg) and a shoulder upper limit of 101 deg. This file follows the maintained description,
  whose sign convention is the one ALOHA's drivers, datasets and gym-aloha use.
-->
<robot name="aloha_vx300s">
  <material name="interbotix_black"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="world"/>
  <!-- ===== left arm: ViperX 300 6DOF (vx300s) ===== -->
  <joint name="left_mount" type="fixed">
    <parent link="world"/>
    <child link="left/base_link"/>
    <origin xyz="-0.469 0.5 0" rpy="0 0 0"/>
  </joint>
  <link name="left/base_link">
    <visual>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.07"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: +-(pi - 1e-5), 79 mm above the base plate -->
  <joint name="left_waist" type="revolute">
    <parent link="left/base_link"/>
    <child link="left/shoulder_link"/>
    <origin xyz="0 0 0.079" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141582654" upper="3.141582654" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="left/shoulder_link">
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.05"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: -106 .. +72 deg; positive tips the arm forward -->
  <joint name="left_shoulder" type="revolute">
    <parent link="left/shoulder_link"/>
    <child link="left/upper_arm_link"/>
    <origin xyz="0 0 0.04805" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.850049007" upper="1.256637061" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="left/upper_arm_link">
    <visual>
      <origin xyz="0.03 0 0.15" rpy="0 0 0"/>
      <geometry><box size="0.06 0.06 0.3"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: -101 .. +92 deg; upper arm 300 mm with a 59.55 mm offset -->
  <joint name="left_elbow" type="revolute">
    <parent link="left/upper_arm_link"/>
    <child link="left/upper_forearm_link"/>
    <origin xyz="0.05955 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.762782545" upper="1.605702912" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="left/upper_forearm_link">
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.03" length="0.2"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: +-(pi - 1e-5) -->
  <joint name="left_forearm_roll" type="revolute">
    <parent link="left/upper_forearm_link"/>
    <child link="left/lower_forearm_link"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.141582654" upper="3.141582654" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="left/lower_forearm_link">
    <visual>
      <origin xyz="0.05 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.03" length="0.1"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: -107 .. +128 deg; forearm 200 + 100 mm -->
  <joint name="left_wrist_angle" type="revolute">
    <parent link="left/lower_forearm_link"/>
    <child link="left/wrist_link"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.8675023" upper="2.234021443" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="left/wrist_link">
    <visual>
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.05 0.05"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: +-(pi - 1e-5) -->
  <joint name="left_wrist_rotate" type="revolute">
    <parent link="left/wrist_link"/>
    <child link="left/gripper_link"/>
    <origin xyz="0.069744 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.141582654" upper="3.141582654" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="left/gripper_link">
    <visual>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.09 0.05"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- the fingers' frame: the vendor's ee_arm (42.825 mm) + gripper bar (25.875 mm) -->
  <joint name="left_fingers_mount" type="fixed">
    <parent link="left/gripper_link"/>
    <child link="left/fingers_link"/>
    <origin xyz="0.0687 0 0" rpy="0 0 0"/>
  </joint>
  <link name="left/fingers_link">
  </link>
  <!-- the stack's gripper joint: one finger's distance from the centre line (m); the
       vendor's left_finger. The other finger mirrors it (the vendor's right_finger). -->
  <joint name="left_gripper" type="prismatic">
    <parent link="left/fingers_link"/>
    <child link="left/left_finger_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.021" upper="0.057" velocity="1" effort="5"/>
  </joint>
  <link name="left/left_finger_link">
    <visual>
      <origin xyz="0.03 0.005 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.01 0.02"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <joint name="left_gripper_mirror" type="prismatic">
    <parent link="left/fingers_link"/>
    <child link="left/right_finger_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.057" upper="-0.021" velocity="1" effort="5"/>
    <mimic joint="left_gripper" multiplier="-1" offset="0"/>
  </joint>
  <link name="left/right_finger_link">
    <visual>
      <origin xyz="0.03 -0.005 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.01 0.02"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- the gripper frame: the pinch point between the fingertips (vendor ee_gripper) -->
  <joint name="left_ee_gripper" type="fixed">
    <parent link="left/fingers_link"/>
    <child link="left/ee_gripper_link"/>
    <origin xyz="0.0385 0 0" rpy="0 0 0"/>
  </joint>
  <link name="left/ee_gripper_link">
  </link>
  <!-- ===== right arm: ViperX 300 6DOF (vx300s) ===== -->
  <joint name="right_mount" type="fixed">
    <parent link="world"/>
    <child link="right/base_link"/>
    <origin xyz="0.469 0.5 0" rpy="0 0 3.141592654"/>
  </joint>
  <link name="right/base_link">
    <visual>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.07"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: +-(pi - 1e-5), 79 mm above the base plate -->
  <joint name="right_waist" type="revolute">
    <parent link="right/base_link"/>
    <child link="right/shoulder_link"/>
    <origin xyz="0 0 0.079" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141582654" upper="3.141582654" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="right/shoulder_link">
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.05"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: -106 .. +72 deg; positive tips the arm forward -->
  <joint name="right_shoulder" type="revolute">
    <parent link="right/shoulder_link"/>
    <child link="right/upper_arm_link"/>
    <origin xyz="0 0 0.04805" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.850049007" upper="1.256637061" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="right/upper_arm_link">
    <visual>
      <origin xyz="0.03 0 0.15" rpy="0 0 0"/>
      <geometry><box size="0.06 0.06 0.3"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: -101 .. +92 deg; upper arm 300 mm with a 59.55 mm offset -->
  <joint name="right_elbow" type="revolute">
    <parent link="right/upper_arm_link"/>
    <child link="right/upper_forearm_link"/>
    <origin xyz="0.05955 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.762782545" upper="1.605702912" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="right/upper_forearm_link">
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.03" length="0.2"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: +-(pi - 1e-5) -->
  <joint name="right_forearm_roll" type="revolute">
    <parent link="right/upper_forearm_link"/>
    <child link="right/lower_forearm_link"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.141582654" upper="3.141582654" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="right/lower_forearm_link">
    <visual>
      <origin xyz="0.05 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.03" length="0.1"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: -107 .. +128 deg; forearm 200 + 100 mm -->
  <joint name="right_wrist_angle" type="revolute">
    <parent link="right/lower_forearm_link"/>
    <child link="right/wrist_link"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.8675023" upper="2.234021443" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="right/wrist_link">
    <visual>
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.05 0.05"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- vendor: +-(pi - 1e-5) -->
  <joint name="right_wrist_rotate" type="revolute">
    <parent link="right/wrist_link"/>
    <child link="right/gripper_link"/>
    <origin xyz="0.069744 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.141582654" upper="3.141582654" velocity="3.141592654" effort="10"/>
  </joint>
  <link name="right/gripper_link">
    <visual>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.09 0.05"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- the fingers' frame: the vendor's ee_arm (42.825 mm) + gripper bar (25.875 mm) -->
  <joint name="right_fingers_mount" type="fixed">
    <parent link="right/gripper_link"/>
    <child link="right/fingers_link"/>
    <origin xyz="0.0687 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right/fingers_link">
  </link>
  <!-- the stack's gripper joint: one finger's distance from the centre line (m); the
       vendor's left_finger. The other finger mirrors it (the vendor's right_finger). -->
  <joint name="right_gripper" type="prismatic">
    <parent link="right/fingers_link"/>
    <child link="right/left_finger_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.021" upper="0.057" velocity="1" effort="5"/>
  </joint>
  <link name="right/left_finger_link">
    <visual>
      <origin xyz="0.03 0.005 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.01 0.02"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <joint name="right_gripper_mirror" type="prismatic">
    <parent link="right/fingers_link"/>
    <child link="right/right_finger_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.057" upper="-0.021" velocity="1" effort="5"/>
    <mimic joint="right_gripper" multiplier="-1" offset="0"/>
  </joint>
  <link name="right/right_finger_link">
    <visual>
      <origin xyz="0.03 -0.005 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.01 0.02"/></geometry>
      <material name="interbotix_black"/>
    </visual>
  </link>
  <!-- the gripper frame: the pinch point between the fingertips (vendor ee_gripper) -->
  <joint name="right_ee_gripper" type="fixed">
    <parent link="right/fingers_link"/>
    <child link="right/ee_gripper_link"/>
    <origin xyz="0.0385 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right/ee_gripper_link">
  </link>
</robot>
