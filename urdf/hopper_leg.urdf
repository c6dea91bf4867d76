<?xml version="1.0"?>
<!-- The hopping leg of hopper_actuator, from the parameters' defaults (params/default.yaml):
     a 200 kg body carrying the cylinder barrel, the piston rod (25 mm piston, 16 mm rod,
     0.1 m stroke) on the prismatic joint leg_extension, and the foot. hopper_node publishes
     this text on /robot_description and the leg's pose on /tf (world -> base_link, the
     body's height; base_link -> foot, the extension) and /joint_states.
     leg_extension = 0 is the retracted leg standing on its stop. -->
<robot name="hopper_leg">
  <material name="body"><color rgba="0.6 0.6 0.65 1.0"/></material>
  <material name="barrel"><color rgba="0.2 0.35 0.7 1.0"/></material>
  <material name="rod"><color rgba="0.85 0.85 0.85 1.0"/></material>
  <material name="foot"><color rgba="0.15 0.15 0.15 1.0"/></material>

  <link name="world"/>

  <!-- The body: 200 kg (load.mass) on top of the cylinder. -->
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.05"/>
      <geometry><box size="0.3 0.3 0.1"/></geometry>
      <material name="body"/>
    </visual>
    <!-- The cylinder barrel below the body: 0.1 m stroke plus the piston and the glands. -->
    <visual>
      <origin xyz="0 0 -0.075"/>
      <geometry><cylinder radius="0.02" length="0.15"/></geometry>
      <material name="barrel"/>
    </visual>
    <inertial>
      <mass value="200.0"/>
      <inertia ixx="3.2" ixy="0" ixz="0" iyy="3.2" iyz="0" izz="3.0"/>
    </inertial>
  </link>

  <!-- base_link is placed in world by hopper_node's /tf (the body's height). -->
  <joint name="body" type="floating">
    <parent link="world"/>
    <child link="base_link"/>
  </joint>

  <!-- The piston rod and foot (leg.foot_mass 0.5 kg) slide out of the barrel: at
       leg_extension = x the foot is 0.2 + x below base_link. -->
  <link name="foot">
    <visual>
      <origin xyz="0 0 0.1"/>
      <geometry><cylinder radius="0.008" length="0.2"/></geometry>
      <material name="rod"/>
    </visual>
    <visual>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="foot"/>
    </visual>
    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0001"/>
    </inertial>
  </link>

  <joint name="leg_extension" type="prismatic">
    <parent link="base_link"/>
    <child link="foot"/>
    <origin xyz="0 0 -0.2"/>
    <axis xyz="0 0 -1"/>
    <!-- cylinder.stroke; effort: the stall force p_s*A_p = 210 bar * 4.91 cm^2. -->
    <limit lower="0.0" upper="0.1" effort="10308" velocity="2.0"/>
  </joint>
</robot>
