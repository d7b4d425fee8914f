use super::escape::{esc, href, jtext, ladder};
use super::page::fill;
use super::scene::scene_view;
use super::*;
use irrcache_reference::image::Image;
use serde_json::json;

#[test]
fn the_template_is_filled_in_one_pass() {
    // a value that looks like a placeholder stays text
    assert_eq!(fill("<t>{{A}}</t><b>{{B}}</b>{{C}}", &[("A", "{{B}}"), ("B", "x")]), "<t>{{B}}</t><b>x</b>{{C}}");
    assert_eq!(fill("{{", &[]), "{{");
    assert_eq!(jtext(Some(&json!("<img src=x onerror=alert(1)>"))), "&lt;img src=x onerror=alert(1)&gt;");
    assert_eq!(jtext(Some(&json!(12))), "12");
    assert_eq!(jtext(None), "?");
    // the CSP names the script by its SHA-256 (base64): the known digest of "abc"
    assert_eq!(script_hash("abc"), "sha256-ungWv48Bz+pBQUDeXa4iI7ADYaOWF3qctBD/YfIAFa0=");
}

#[test]
fn file_names_are_plain() {
    assert_eq!(view_file("cornell-box", "pt+oidn", "16 spp", ViewKind::Image), "view/cornell-box/pt-oidn_16-spp.png");
    assert_eq!(
        view_file("cornell box", "ic", "accuracy 0.2, 16 spp", ViewKind::Flip),
        "view/cornell_box/ic_accuracy-0.2-16-spp-flip.png"
    );
    assert_eq!(href("a b/ü.png"), "a%20b/%C3%BC.png");
    assert_eq!(ladder(Some(&json!([[0.4000000059604645, 4], [0.1, 64]]))), "0.4:4, 0.1:64");
    assert_eq!(ladder(Some(&json!([16, 1024]))), "16, 1024");
    assert_eq!(esc("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
}

fn report(dir: &Path, with_views: bool) -> Value {
    let runs = json!([
        { "method": "pt", "setting": "4 spp", "seconds": 0.1, "psnr_linear": 20.0, "flip": 0.3, "order": 0, "steal": 0.125 },
        { "method": "pt", "setting": "64 spp", "seconds": 1.0, "psnr_linear": 30.0, "flip": 0.1 },
        { "method": "pt", "setting": "1024 spp", "seconds": 16.0, "psnr_linear": 42.0, "flip": 0.02 },
        { "method": "ic", "setting": "accuracy 0.2, 4 spp", "seconds": 0.4, "psnr_linear": 31.0, "acceleration": 2.5 },
        { "method": "ic", "setting": "accuracy 0.2, 64 spp", "seconds": 1.2, "psnr_linear": 33.0, "acceleration": 1.5, "baseline_seconds_same_flip": null, "acceleration_flip": null },
        { "method": "ic+oidn", "setting": "accuracy 0.2, 4 spp", "seconds": 0.45, "psnr_linear": 34.0 },
        { "method": "ic+oidn", "setting": "accuracy 0.2, 64 spp", "seconds": 1.25, "psnr_linear": 35.0 }
    ]);
    let r = json!({ "scenes": [{ "scene": "box </script>", "width": 4, "height": 4, "runs": runs, "table2": { "total_seconds": 0.4 }, "files": [] }] });
    if with_views {
        let img = Image::new(4, 4);
        write_reference_view(dir, "box </script>", &img).unwrap();
        for x in r["scenes"][0]["runs"].as_array().unwrap() {
            write_views(
                dir,
                "box </script>",
                x["method"].as_str().unwrap(),
                x["setting"].as_str().unwrap(),
                &img,
                &img,
            )
            .unwrap();
        }
    }
    r
}

#[test]
fn equal_time_picks_nearest_in_log_time() {
    let d = tempfile::tempdir().unwrap();
    let r = report(d.path(), true);
    let s = scene_view(&r["scenes"][0], d.path()).unwrap();
    assert!(!s.legacy);
    // Table 2's run (0.4 s) is the IC shown; PT nearest to 0.4 s in log time is 64 spp (1 s: ×2.5 vs 4 spp's ×4)
    assert_eq!(s.best_ic, Some(3));
    assert_eq!(s.equal_time["ic"], 3);
    assert_eq!(s.equal_time["pt"], 1);
    assert_eq!(s.equal_time["ic+oidn"], 5, "IC + OIDN: the best IC run's setting");
    assert!(!s.equal_time.contains_key("pt+oidn"), "no PT + OIDN runs, no PT + OIDN view");
    assert!(d.path().join("view/box___script_/ic_accuracy-0.2-4-spp-flip.png").is_file());
}

#[test]
fn page_escapes_and_lists_every_image() {
    let d = tempfile::tempdir().unwrap();
    let r = report(d.path(), true);
    let html = page(&r, d.path()).unwrap();
    assert!(!html.contains("box </script>"), "a scene name must not close the script or break the markup");
    assert!(html.contains("box &lt;/script&gt;"));
    // the IC run with null FLIP fields lies outside the ladder; the one without them (an older audit) is blank
    assert_eq!(html.matches("outside the ladder").count(), 1, "{html}");
    // 1 reference + 7 runs × 3 images, each in the preload list
    let pre = &html[html.find("class=\"preload\"").unwrap()..];
    assert_eq!(pre.matches("<img ").count(), 22);
    for tag in ["{{", "}}"] {
        assert!(!html.contains(tag), "a template placeholder was left: {tag}");
    }
    assert!(html.contains("id=\"run-box___script_-3\" class=\"link eq\""));
    // a run's place in the schedule and its steal (from 1, in %), blank where the audit has neither
    assert!(html.contains("<td>1</td><td>12.5 %</td>"), "{html}");
    assert_eq!(html.matches("<td></td><td></td><td><a href").count(), 6, "{html}");
}

#[test]
fn legacy_audit_shows_what_it_has() {
    let d = tempfile::tempdir().unwrap();
    let r = report(d.path(), false);
    let img = Image::new(4, 4);
    img.write_png(&d.path().join("ic-box___script_.png"), 0.0).unwrap();
    img.write_png(&d.path().join("reference-box___script_.png"), 0.0).unwrap();
    let s = scene_view(&r["scenes"][0], d.path()).unwrap();
    assert!(s.legacy);
    assert_eq!(s.reference.as_deref(), Some("reference-box___script_.png"));
    assert_eq!(s.runs[3].img.as_deref(), Some("ic-box___script_.png"));
    assert!(s.runs[3].diff.is_none() && s.runs[0].img.is_none());
    assert_eq!(s.equal_time.keys().collect::<Vec<_>>(), ["ic"]);
    let html = page(&r, d.path()).unwrap();
    assert!(html.contains("predates the viewer"));
}

#[test]
fn not_an_audit_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    assert!(page(&json!({ "x": 1 }), d.path()).is_err());
    assert!(write_html(d.path()).is_err(), "no report.json");
}
