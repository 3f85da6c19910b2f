<!-- The Hopper of PyBullet's HopperBulletEnv-v0, written from the task's table (shared/hopper-spec.md).
     Bullet's MJCF importer reads positions in the body frames, which all sit at the origin here,
     so every position below is also a world position. Angles in degrees. -->
<mujoco model="hopper">
  <compiler angle="degree" inertiafromgeom="true"/>
  <default>
    <joint limited="true"/>
    <geom conaffinity="1" condim="1" contype="1" friction="0.8 0.1 0.1"/>
  </default>
  <worldbody>
    <body name="torso">
      <joint name="ignore1" type="slide" axis="1 0 0" pos="0 0 0" limited="false"/>
      <joint name="ignore2" type="slide" axis="0 0 1" pos="0 0 0" limited="false"/>
      <joint name="ignore3" type="hinge" axis="0 1 0" pos="0 0 0" limited="false"/>
      <geom name="torso_geom" type="capsule" fromto="0 0 1.45 0 0 1.05" size="0.05"/>
      <body name="thigh">
        <joint name="thigh_joint" type="hinge" axis="0 -1 0" pos="0 0 1.05" range="-150 0"/>
        <geom name="thigh_geom" type="capsule" fromto="0 0 1.05 0 0 0.6" size="0.05"/>
        <body name="leg">
          <joint name="leg_joint" type="hinge" axis="0 -1 0" pos="0 0 0.6" range="-150 0"/>
          <geom name="leg_geom" type="capsule" fromto="0 0 0.6 0 0 0.1" size="0.04"/>
          <body name="foot">
            <joint name="foot_joint" type="hinge" axis="0 -1 0" pos="0 0 0.1" range="-45 45"/>
            <geom name="foot_geom" type="capsule" fromto="-0.13 0 0.1 0.26 0 0.1" size="0.06"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
