<!-- SIMULATION: the sim bridge stands in for the Go2, the D435i, the head and
     FAST-LIO2; travexplorer-go2 runs exactly as on the robot, with the
     simulation-only ground-truth perception. Run with
    ROS_PACKAGE_PATH=<build>/ros (docs/go2.md). lockstep:=true runs both on
    simulated time (/clock, /use_sim_time): reproducible, faster than real time. -->
<launch>
  <arg name="episode" default="0"/>
  <arg name="target" default="chair"/>   <!-- must be the episode's category (see /sim/ground_truth) -->
  <arg name="config" default="$(find travexplorer_go2)/config/go2.yaml"/>
  <arg name="rviz" default="false"/>
  <arg name="lockstep" default="false"/>

  <param name="/use_sim_time" value="$(arg lockstep)"/>
  <node unless="$(arg lockstep)" pkg="travexplorer_go2" type="travexplorer-go2-simbridge" name="simbridge"
        output="screen" args="--episode $(arg episode)"/>
  <node if="$(arg lockstep)" pkg="travexplorer_go2" type="travexplorer-go2-simbridge" name="simbridge"
        output="screen" args="--episode $(arg episode) --lockstep"/>
  <node unless="$(arg lockstep)" pkg="travexplorer_go2" type="travexplorer-go2" name="travexplorer_go2"
        output="screen" required="true"
        args="--config $(arg config) --perception sim --target $(arg target) --report go2_sim_results.jsonl"/>
  <node if="$(arg lockstep)" pkg="travexplorer_go2" type="travexplorer-go2" name="travexplorer_go2"
        output="screen" required="true"
        args="--config $(arg config) --perception sim --target $(arg target) --report go2_sim_results.jsonl --lockstep"/>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find travexplorer_go2)/rviz/go2.rviz"/>
</launch>
