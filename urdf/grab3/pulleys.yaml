# GRAB (University of Bologna, the 3-cable under-actuated prototype), pulley radii 15-23 mm.
# Source: the calibrated numbers of IRMA-LAB/cdpr_matlab, config/Grab_prototype_33.json,
# commit 140c33b5b9572cd4d0fcfd893ec3c11f332b974e (that repository has no license file: only
# the numbers are used here, with this citation; the file itself is not distributed).
# Mapping (as cdpr_pin.importers.grab_json): the active actuators 0, 4, 6 -> cable_1..3;
# pos_OD_glob -> pulley_point, vers_i/j/k -> axes x/y/z, radius -> radius;
# rotation_parametrization TAIT_BRYAN -> tait_bryan.
# Cable 1: the file's vers_k [-0.999997363202187, 0.001923144529993, 0.001255031390393] is not
#   vers_i x vers_j (sign of its z component, |A^T A - I| = 2.5e-3); axes.z here is
#   vers_i x vers_j, so the frame is orthonormal to 1e-12 and nothing is projected on load.
# gravity = -9.80665 m/s^2 * gravity_axis of the file (the calibrated axis, 0.98 deg from -z).
# Pulley frames as in the source: cables 1 and 3 have z_i along -x, away from the workspace,
# and wrap 112.8 and 113.3 deg at home (cable 2: 90.4 deg). cdpr_matlab computes the lengths
# with the same Eqs. 2.10, 2.18, 2.23, so its calibration identified them with these wraps:
# the far-side wrap is by design: far_side_wrap on cables 1 and 3 (cdpr_pin.model.pulley_check).
# home_pose: the equilibrium (inverse geometrico-static, tension limits (1 N, inf)) for the
# controlled x, y, z = [-0.26, 1.18, -0.5] m (above the centroid of the pulley triangle):
# tensions [37.86, 39.62, 39.51] N, stable.
name: grab3
urdf: platform.urdf
orientation: tait_bryan
gravity: [0.06927058096306775, -0.15351661674892816, -9.805203641816677]
cables:
- name: cable_1
  anchor_frame: anchor_1
  pulley_point: [-0.964543778946725, 0.024177559390549, 0.780077688536437]
  radius: 0.017042763371291
  far_side_wrap: true
  axes:
    x: [0.001923143015411, 0.999998150755849, -2.413611216760391e-06]
    y: [0.001255033711257, 0.0, -0.999999212444882]
    z: [-0.9999973632021874, 0.0019231384716664327, -0.00125503139039325]
- name: cable_2
  anchor_frame: anchor_2
  pulley_point: [1.145032609779645, 1.187768081164137, 0.767628999396484]
  radius: 0.023407121035722
  axes:
    x: [-0.999999174519174, 0.001284896792268, -1.097013481808639e-06]
    y: [0.0, -0.000853775251510945, -0.999999635533844]
    z: [-0.00128489726056972, -0.999998810053319, 0.000853774546735845]
- name: cable_3
  anchor_frame: anchor_3
  pulley_point: [-0.966924861743611, 2.33710556337799, 0.74320132249081]
  radius: 0.015270180375675
  far_side_wrap: true
  axes:
    x: [-0.00316439625174137, -0.999994993263112, -6.71352503727247e-06]
    y: [-0.00212157688041628, 0.0, 0.999997749453238]
    z: [-0.999992742727617, 0.00316440337337913, -0.00212156625823906]
controlled: [x, y, z]
home_pose: [-0.26, 1.18, -0.5, 0.008153068957, -0.001725075955, -0.000680667324]
