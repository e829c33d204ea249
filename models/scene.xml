<!-- The sheet in a scene: floor at z = 0, lights, an overall camera, and an offscreen
     framebuffer large enough for 1920x1080 video. -->
<mujoco model="sheet scene">
  <include file="sheet.xml"/>

  <visual>
    <!-- offscreen framebuffer [px]: enough for 1920x1080, and for two 960 px views side by side -->
    <global offwidth="1920" offheight="1080"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <quality shadowsize="4096"/>
    <!-- shadowclip: the sun's shadow map covers 3 x extent, so the floor far off stays clean -->
    <map znear="0.01" zfar="50" shadowclip="3"/>
  </visual>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.75 0.85 0.95" rgb2="0.3 0.45 0.65"
             width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.82 0.82 0.8" rgb2="0.68 0.7 0.7"
             width="512" height="512" mark="edge" markrgb="0.5 0.5 0.5"/>
    <material name="floor" texture="floor" texrepeat="10 10" reflectance="0.05"/>
  </asset>

  <worldbody>
    <light name="sun" pos="1 -1 6" dir="-0.2 0.2 -1" directional="true" castshadow="true"
           diffuse="0.7 0.7 0.7"/>
    <!-- the floor plane at z = 0 (20 x 20 m) -->
    <geom name="floor" type="plane" size="10 10 0.05" material="floor"/>
    <!-- fixed camera framing a 1.5 m drop drifting along +x -->
    <camera name="overall" pos="0.6 -3.6 1.2" xyaxes="1 0 0 0 0.25 1" fovy="45"/>
  </worldbody>
</mujoco>
