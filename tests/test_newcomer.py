"""What a newcomer meets first (issue 21, item 5): errors that say what is wrong.

* a body that is not JSON gets 415 naming the content type, whatever the endpoint;
* an unknown region's message lists every region that could be served: built-in,
  configured and built from files into the cache;
* ``GET /regions`` names a region's DEM files, never the server's paths to them;
* a region built without ``--country`` takes the country of the nearest GeoNames places
  to its roads (Monaco's extract: MC) and says so; an unknown country code says that
  untagged roads fall back to the region's means.
"""

from __future__ import annotations

import pytest

from app.graph import default_data_dir, load_region, region_from_files

BODY = '{"origin": {"lat": 42.5063, "lon": 1.5218}, "destination": {"lat": 42.5440, "lon": 1.5960}}'


@pytest.mark.parametrize("path", ["/route", "/route/profiles", "/synthesize", "/energy"])
def test_a_body_that_is_not_json_is_a_415(andorra_client, path):
    for ctype in ("text/plain", "application/x-www-form-urlencoded"):
        r = andorra_client.post(path, content=BODY, headers={"content-type": ctype})
        assert r.status_code == 415, r.text
        detail = r.json()["detail"][0]
        assert detail["loc"] == ["header", "content-type"] and ctype in detail["msg"]


def test_json_with_a_charset_is_json(andorra_client):
    r = andorra_client.post("/route", content=BODY,
                    headers={"content-type": "application/json; charset=utf-8"})  # fmt: skip
    assert r.status_code == 200, r.text


def test_unknown_region_lists_what_can_be_served(tmp_path):
    osm = default_data_dir() / "osm" / "monaco.osm.gz"
    load_region(region_from_files("my-monaco", [osm], [], "MC"), cache_dir=tmp_path)
    with pytest.raises(KeyError) as err:
        load_region("nowhere", cache_dir=tmp_path)
    msg = err.value.args[0]
    assert "unknown region 'nowhere'" in msg
    for name in ("andorra", "monaco", "my-monaco"):  # built-in, and built from files
        assert name in msg


def test_regions_name_dem_files_not_server_paths(andorra_client):
    (a,) = andorra_client.get("/regions").json()
    files = a["elevation"]["dem_files"]
    assert files == ["N42E001.hgt.zip"]
    assert all("/" not in f for f in files)


def test_the_country_is_inferred_or_the_fallback_named(tmp_path):
    osm = default_data_dir() / "osm" / "monaco.osm.gz"
    guessed = load_region(region_from_files("mc-guess", [osm], [], ""), cache_dir=tmp_path)
    assert guessed.meta["country"] == "MC"
    assert any("inferred MC" in w for w in guessed.meta["warnings"])
    unknown = load_region(region_from_files("mc-xx", [osm], [], "XX"), cache_dir=tmp_path)
    assert any("country XX has no legal speed table" in w for w in unknown.meta["warnings"])
