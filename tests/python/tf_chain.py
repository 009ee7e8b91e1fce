"""Composing a tf chain, for the scripts that check the project's /tf
(check_mcap.py on run.mcap, ros2_peer.py live over DDS): quaternions as
(x, y, z, w), as geometry_msgs writes them."""


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def rotate(q, v):
    x, y, z, w = q
    conj = (-x, -y, -z, w)
    r = quat_mul(quat_mul(q, (v[0], v[1], v[2], 0.0)), conj)
    return r[:3]


def compose(transforms):
    """The position of the last child in the first parent, for
    geometry_msgs/TransformStamped in order parent to child."""
    q = (0.0, 0.0, 0.0, 1.0)
    p = (0.0, 0.0, 0.0)
    for t in transforms:
        tr = t.transform.translation
        r = t.transform.rotation
        moved = rotate(q, (tr.x, tr.y, tr.z))
        p = (p[0] + moved[0], p[1] + moved[1], p[2] + moved[2])
        q = quat_mul(q, (r.x, r.y, r.z, r.w))
    return p
