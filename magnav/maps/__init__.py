"""magnav.maps.grid."""
