<!-- One docking in the simulator: sim_node + wheel_controller_node + docking_node.
     roslaunch agv_docking docking.launch wall:=L real_time_factor:=5
     [model_path:=runs/model/model.ts max_docking_distance_mm:=3000] -->
<launch>
  <arg name="wall" default="straight"/>
  <arg name="config" default=""/>
  <arg name="controller" default="default"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="autostart" default="true"/>
  <arg name="range_units" default="mm"/>
  <!-- pololu | tfmini | laser | fused (README "Sensor sources"); world: README "Worlds" -->
  <arg name="sensor" default="pololu"/>
  <arg name="world" default=""/>
  <arg name="noise" default="true"/>
  <arg name="model_path" default=""/>
  <arg name="max_docking_distance_mm" default="20000"/>
  <!-- CPUs of the loop's nodes ("any" leaves a node where the OS puts it): the simulator and
       the wheel loop share one, the docking controller runs on another (README: ~cpus) -->
  <arg name="sim_cpus" default="0"/>
  <arg name="wheel_cpus" default="0"/>
  <arg name="docking_cpus" default="1"/>
  <!-- wall seconds a node waits for the others' messages of a step before it steps on
       without them (README "Lockstep"): longer keeps a loaded machine in step -->
  <arg name="lockstep_timeout_s" default="0.1"/>
  <param name="/use_sim_time" value="true"/>

  <node pkg="agv_docking" type="sim_node.py" name="sim_node" output="screen" required="true">
    <rosparam command="load" file="$(find agv_docking)/config/sim_node.yaml"/>
    <param name="wall" value="$(arg wall)"/>
    <param name="config" value="$(arg config)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <param name="range_units" value="$(arg range_units)"/>
    <param name="noise" value="$(arg noise)"/>
    <param name="controller_sensor" value="$(arg sensor)"/>
    <param name="world" value="$(arg world)"/>
    <param name="cpus" value="$(arg sim_cpus)"/>
    <param name="lockstep_timeout_s" value="$(arg lockstep_timeout_s)"/>
  </node>

  <node pkg="agv_docking" type="wheel_controller_node.py" name="wheel_controller_node"
        output="screen" required="true">
    <rosparam command="load" file="$(find agv_docking)/config/wheel_controller_node.yaml"/>
    <param name="config" value="$(arg config)"/>
    <param name="controller" value="$(arg controller)"/>
    <param name="lockstep" value="true"/>
    <param name="lockstep_timeout_s" value="$(arg lockstep_timeout_s)"/>
    <param name="cpus" value="$(arg wheel_cpus)"/>
  </node>

  <node pkg="agv_docking" type="docking_node.py" name="docking_node" output="screen"
        required="true">
    <rosparam command="load" file="$(find agv_docking)/config/docking_node.yaml"/>
    <param name="wall" value="$(arg wall)"/>
    <param name="config" value="$(arg config)"/>
    <param name="controller" value="$(arg controller)"/>
    <param name="autostart" value="$(arg autostart)"/>
    <param name="range_units" value="$(arg range_units)"/>
    <param name="sensor" value="$(arg sensor)"/>
    <param name="lockstep" value="true"/>
    <param name="lockstep_timeout_s" value="$(arg lockstep_timeout_s)"/>
    <param name="model_path" value="$(arg model_path)"/>
    <param name="max_docking_distance_mm" value="$(arg max_docking_distance_mm)"/>
    <param name="cpus" value="$(arg docking_cpus)"/>
  </node>
</launch>
