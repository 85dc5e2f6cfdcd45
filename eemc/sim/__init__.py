"""PyBullet scenes and characters (thesis §4.4.1, §5.7.2)."""
