// Local NED frames of different plans: carrying metres from one plan's origin to another's
// through latitude and longitude, with the flat-earth approximation the map uses (fine over
// the few km of a fleet's area). Pure: no DOM, tested in plain node.

const EARTH_RADIUS_M = 6378137.0;
const DEG = 180 / Math.PI;

/// [n, e] about origin `from` -> [n, e] about origin `to` (both {lat, lon}); unchanged when
/// either is unknown or they are the same point.
export function reframe([n, e], from, to) {
  if (!from || !to || (from.lat === to.lat && from.lon === to.lon)) return [n, e];
  const lat = from.lat + (n / EARTH_RADIUS_M) * DEG;
  const lon = from.lon + (e / (EARTH_RADIUS_M * Math.cos(from.lat / DEG))) * DEG;
  return [((lat - to.lat) / DEG) * EARTH_RADIUS_M, ((lon - to.lon) / DEG) * EARTH_RADIUS_M * Math.cos(to.lat / DEG)];
}
