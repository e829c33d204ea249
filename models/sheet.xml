<!-- The sheet alone: one free body with a thin box geom.
     Sizes and mass here are the report's (0.2 x 0.15 x 0.001 m, 0.01 kg); sheetmj replaces
     them from the scenario through mujoco.MjSpec at load time, so this one file serves
     every scenario. The box's inertia about its centre is exactly the report's
     m(h^2+t^2)/12, m(w^2+t^2)/12, m(w^2+h^2)/12. -->
<mujoco model="sheet">
  <asset>
    <texture name="sheet" type="2d" builtin="checker" rgb1="0.95 0.45 0.1" rgb2="0.85 0.3 0.05"
             width="64" height="64"/>
    <material name="sheet" texture="sheet" texrepeat="4 3" specular="0.2" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="sheet" pos="0 0 1.5">
      <freejoint name="sheet"/>
      <!-- size = half sizes (w/2, h/2, t/2) [m]; mass [kg] -->
      <geom name="sheet" type="box" size="0.1 0.075 0.0005" mass="0.01" material="sheet"
            rgba="0.95 0.45 0.1 1"/>
      <camera name="closeup" mode="trackcom" pos="0.45 -0.45 0.25" xyaxes="1 1 0 -0.25 0.25 1"/>
    </body>
  </worldbody>
</mujoco>
