<?xml version="1.0" encoding="utf-8"?>
<!--
  brdfval cylinder scene (after Filip & Vavra 2014, Figure 3): a horizontal cylinder lit by a
  point light just above the camera, plus a dim uniform environment.

  The cylinder's axis runs along world x (horizontal on screen) and is longer than the view.
  Its tangent s is circumferential (vertical on screen) and t is the axis, so a table's
  phi = 0 axis goes around the cylinder and phi = 90 degrees along it.

  Parameters (mitsuba.load_file(path, name=value, ...)):
    brdf      BRDF file read by the `utia` plugin (import brdfval_mitsuba first)
    width, height, spp, max_depth
    env       radiance of the uniform environment
    light     intensity of the point light
-->
<scene version="3.0.0">
    <default name="brdf" value="material.bin"/>
    <default name="width" value="320"/>
    <default name="height" value="192"/>
    <default name="spp" value="64"/>
    <default name="max_depth" value="3"/>
    <default name="env" value="0.1"/>
    <default name="light" value="60.0"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
        <boolean name="hide_emitters" value="true"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="28"/>
        <string name="fov_axis" value="smaller"/>
        <transform name="to_world">
            <lookat origin="0, 0, 4.5" target="0, 0, 0" up="0, 1, 0"/>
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

    <shape type="cylinder" id="object">
        <point name="p0" x="-4" y="0" z="0"/>
        <point name="p1" x="4" y="0" z="0"/>
        <float name="radius" value="0.8"/>
        <bsdf type="utia" id="material">
            <string name="filename" value="$brdf"/>
        </bsdf>
    </shape>

    <emitter type="constant" id="environment">
        <rgb name="radiance" value="$env"/>
    </emitter>

    <emitter type="point" id="light">
        <point name="position" x="0" y="1.5" z="4.5"/>
        <rgb name="intensity" value="$light"/>
    </emitter>
</scene>
