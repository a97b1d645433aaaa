<?xml version="1.0" encoding="utf-8"?>
<!--
  brdfval sphere scene (after Filip & Vavra 2014, Figures 8 and 9): one unit sphere under
  Mitsuba's analytic sky with its sun in the upper left, behind the camera (no files needed).

  The sphere's pole points up (world +y), so its tangent s runs along the latitude circles
  (horizontal on screen) and t along the meridians: a table's phi = 0 axis is horizontal.

  Parameters (mitsuba.load_file(path, name=value, ...)):
    brdf      BRDF file read by the `utia` plugin (import brdfval_mitsuba first)
    width, height, spp, max_depth
    sky       scale of the sky radiance (Hosek-Wilkie sky of Mitsuba's sunsky emitter)
    sun       scale of the sun
-->
<scene version="3.0.0">
    <default name="brdf" value="material.bin"/>
    <default name="width" value="256"/>
    <default name="height" value="256"/>
    <default name="spp" value="64"/>
    <default name="max_depth" value="3"/>
    <default name="sky" value="1.0"/>
    <default name="sun" value="1.0"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
        <boolean name="hide_emitters" value="true"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="30"/>
        <string name="fov_axis" value="smaller"/>
        <transform name="to_world">
            <lookat origin="0, 0, 4.2" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
            <string name="pixel_format" value="rgb"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="sphere" id="object">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="utia" id="material">
            <string name="filename" value="$brdf"/>
        </bsdf>
    </shape>

    <!-- the sky model is z-up: turned so that the zenith is world +y; the sun direction is in
         world space (towards the sun: upper left, behind the camera, as in sphere.xml) -->
    <emitter type="sunsky" id="environment">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
        </transform>
        <vector name="sun_direction" x="-0.5" y="0.5" z="1"/>
        <float name="turbidity" value="3"/>
        <float name="sky_scale" value="$sky"/>
        <float name="sun_scale" value="$sun"/>
    </emitter>
</scene>
