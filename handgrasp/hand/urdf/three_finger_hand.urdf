<?xml version="1.0"?>
<!--
  three_finger_hand: handgrasp's own test hand, simple enough to check answers by hand.

  Base frame: the palm frame; z up, the palm's top face is z = 0.
  Palm: box 0.12 x 0.12 x 0.02 m, 0.3 kg, centred at z = -0.01.
  Three identical planar fingers f0, f1, f2, mounted on the palm's top face at radius
  r = 0.04 m and azimuth theta = 0, 120, 240 degrees. Each finger frame is
  Rz(theta + pi) at (r cos theta, r sin theta, 0): its x axis points to the palm's centre,
  z up. Joints fK_j1, fK_j2, fK_j3 rotate about the finger frame's y axis; a positive angle
  curls the finger inward (towards the palm axis). With all joints at 0 the fingers stand
  straight up.
  Links (cylinders of radius 0.008 m along the finger's z, uniform density):
    link1 0.05 m, 0.04 kg; link2 0.04 m, 0.03 kg; link3 0.03 m, 0.02 kg.
  Fingertip: sphere of radius 0.01 m, 0.005 kg, centred at the end of link3
  (frame fK_tip, 0.12 m above the finger's mount at q = 0).
  Effort limits [N m]: j1 1.0, j2 0.6, j3 0.3. Position limits [rad]: j1 [-0.3, 1.5],
  j2 and j3 [-0.2, 1.8].
-->
<robot name="three_finger_hand">
  <link name="palm">
    <visual><origin xyz="0 0 -0.01"/><geometry><box size="0.12 0.12 0.02"/></geometry></visual>
    <collision><origin xyz="0 0 -0.01"/><geometry><box size="0.12 0.12 0.02"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 -0.01"/>
      <mass value="0.3"/>
      <inertia ixx="0.00037" ixy="0" ixz="0" iyy="0.00037" iyz="0" izz="0.00072"/>
    </inertial>
  </link>
  <joint name="f0_j1" type="revolute">
    <parent link="palm"/>
    <child link="f0_link1"/>
    <origin xyz="0.04 0 0" rpy="0 0 3.1415926535897931"/>
    <axis xyz="0 1 0"/>
    <limit effort="1" lower="-0.3" upper="1.5" velocity="5"/>
  </joint>
  <link name="f0_link1">
    <visual><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.008" length="0.05"/></geometry></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.008" length="0.05"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.025"/>
      <mass value="0.04"/>
      <inertia ixx="8.973333333e-06" ixy="0" ixz="0" iyy="8.973333333e-06" iyz="0" izz="1.28e-06"/>
    </inertial>
  </link>
  <joint name="f0_j2" type="revolute">
    <parent link="f0_link1"/>
    <child link="f0_link2"/>
    <origin xyz="0 0 0.05"/>
    <axis xyz="0 1 0"/>
    <limit effort="0.6" lower="-0.2" upper="1.8" velocity="5"/>
  </joint>
  <link name="f0_link2">
    <visual><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.008" length="0.04"/></geometry></visual>
    <collision><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.008" length="0.04"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="0.03"/>
      <inertia ixx="4.48e-06" ixy="0" ixz="0" iyy="4.48e-06" iyz="0" izz="9.6e-07"/>
    </inertial>
  </link>
  <joint name="f0_j3" type="revolute">
    <parent link="f0_link2"/>
    <child link="f0_link3"/>
    <origin xyz="0 0 0.04"/>
    <axis xyz="0 1 0"/>
    <limit effort="0.3" lower="-0.2" upper="1.8" velocity="5"/>
  </joint>
  <link name="f0_link3">
    <visual><origin xyz="0 0 0.015"/><geometry><cylinder radius="0.008" length="0.03"/></geometry></visual>
    <collision><origin xyz="0 0 0.015"/><geometry><cylinder radius="0.008" length="0.03"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.015"/>
      <mass value="0.02"/>
      <inertia ixx="1.82e-06" ixy="0" ixz="0" iyy="1.82e-06" iyz="0" izz="6.4e-07"/>
    </inertial>
  </link>
  <joint name="f0_tip_joint" type="fixed">
    <parent link="f0_link3"/>
    <child link="f0_tip"/>
    <origin xyz="0 0 0.03"/>
  </joint>
  <link name="f0_tip">
    <visual><geometry><sphere radius="0.01"/></geometry></visual>
    <collision><geometry><sphere radius="0.01"/></geometry></collision>
    <inertial>
      <mass value="0.005"/>
      <inertia ixx="2e-07" ixy="0" ixz="0" iyy="2e-07" iyz="0" izz="2e-07"/>
    </inertial>
  </link>
  <joint name="f1_j1" type="revolute">
    <parent link="palm"/>
    <child link="f1_link1"/>
    <origin xyz="-0.01999999999999999 0.034641016151377546 0" rpy="0 0 -1.0471975511965983"/>
    <axis xyz="0 1 0"/>
    <limit effort="1" lower="-0.3" upper="1.5" velocity="5"/>
  </joint>
  <link name="f1_link1">
    <visual><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.008" length="0.05"/></geometry></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.008" length="0.05"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.025"/>
      <mass value="0.04"/>
      <inertia ixx="8.973333333e-06" ixy="0" ixz="0" iyy="8.973333333e-06" iyz="0" izz="1.28e-06"/>
    </inertial>
  </link>
  <joint name="f1_j2" type="revolute">
    <parent link="f1_link1"/>
    <child link="f1_link2"/>
    <origin xyz="0 0 0.05"/>
    <axis xyz="0 1 0"/>
    <limit effort="0.6" lower="-0.2" upper="1.8" velocity="5"/>
  </joint>
  <link name="f1_link2">
    <visual><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.008" length="0.04"/></geometry></visual>
    <collision><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.008" length="0.04"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="0.03"/>
      <inertia ixx="4.48e-06" ixy="0" ixz="0" iyy="4.48e-06" iyz="0" izz="9.6e-07"/>
    </inertial>
  </link>
  <joint name="f1_j3" type="revolute">
    <parent link="f1_link2"/>
    <child link="f1_link3"/>
    <origin xyz="0 0 0.04"/>
    <axis xyz="0 1 0"/>
    <limit effort="0.3" lower="-0.2" upper="1.8" velocity="5"/>
  </joint>
  <link name="f1_link3">
    <visual><origin xyz="0 0 0.015"/><geometry><cylinder radius="0.008" length="0.03"/></geometry></visual>
    <collision><origin xyz="0 0 0.015"/><geometry><cylinder radius="0.008" length="0.03"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.015"/>
      <mass value="0.02"/>
      <inertia ixx="1.82e-06" ixy="0" ixz="0" iyy="1.82e-06" iyz="0" izz="6.4e-07"/>
    </inertial>
  </link>
  <joint name="f1_tip_joint" type="fixed">
    <parent link="f1_link3"/>
    <child link="f1_tip"/>
    <origin xyz="0 0 0.03"/>
  </joint>
  <link name="f1_tip">
    <visual><geometry><sphere radius="0.01"/></geometry></visual>
    <collision><geometry><sphere radius="0.01"/></geometry></collision>
    <inertial>
      <mass value="0.005"/>
      <inertia ixx="2e-07" ixy="0" ixz="0" iyy="2e-07" iyz="0" izz="2e-07"/>
    </inertial>
  </link>
  <joint name="f2_j1" type="revolute">
    <parent link="palm"/>
    <child link="f2_link1"/>
    <origin xyz="-0.020000000000000018 -0.034641016151377539 0" rpy="0 0 1.0471975511965974"/>
    <axis xyz="0 1 0"/>
    <limit effort="1" lower="-0.3" upper="1.5" velocity="5"/>
  </joint>
  <link name="f2_link1">
    <visual><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.008" length="0.05"/></geometry></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.008" length="0.05"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.025"/>
      <mass value="0.04"/>
      <inertia ixx="8.973333333e-06" ixy="0" ixz="0" iyy="8.973333333e-06" iyz="0" izz="1.28e-06"/>
    </inertial>
  </link>
  <joint name="f2_j2" type="revolute">
    <parent link="f2_link1"/>
    <child link="f2_link2"/>
    <origin xyz="0 0 0.05"/>
    <axis xyz="0 1 0"/>
    <limit effort="0.6" lower="-0.2" upper="1.8" velocity="5"/>
  </joint>
  <link name="f2_link2">
    <visual><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.008" length="0.04"/></geometry></visual>
    <collision><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.008" length="0.04"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="0.03"/>
      <inertia ixx="4.48e-06" ixy="0" ixz="0" iyy="4.48e-06" iyz="0" izz="9.6e-07"/>
    </inertial>
  </link>
  <joint name="f2_j3" type="revolute">
    <parent link="f2_link2"/>
    <child link="f2_link3"/>
    <origin xyz="0 0 0.04"/>
    <axis xyz="0 1 0"/>
    <limit effort="0.3" lower="-0.2" upper="1.8" velocity="5"/>
  </joint>
  <link name="f2_link3">
    <visual><origin xyz="0 0 0.015"/><geometry><cylinder radius="0.008" length="0.03"/></geometry></visual>
    <collision><origin xyz="0 0 0.015"/><geometry><cylinder radius="0.008" length="0.03"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0.015"/>
      <mass value="0.02"/>
      <inertia ixx="1.82e-06" ixy="0" ixz="0" iyy="1.82e-06" iyz="0" izz="6.4e-07"/>
    </inertial>
  </link>
  <joint name="f2_tip_joint" type="fixed">
    <parent link="f2_link3"/>
    <child link="f2_tip"/>
    <origin xyz="0 0 0.03"/>
  </joint>
  <link name="f2_tip">
    <visual><geometry><sphere radius="0.01"/></geometry></visual>
    <collision><geometry><sphere radius="0.01"/></geometry></collision>
    <inertial>
      <mass value="0.005"/>
      <inertia ixx="2e-07" ixy="0" ixz="0" iyy="2e-07" iyz="0" izz="2e-07"/>
    </inertial>
  </link>
</robot>
