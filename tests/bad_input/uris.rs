//! What a scene may read: files inside its own folder, never a FIFO or a device, and no contents in a message.
use super::*;

/// A scene folder in a temp dir, a secret file beside it (outside the folder), and the quad's buffer as quad.bin.
fn scene_dir() -> (tempfile::TempDir, std::path::PathBuf) {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("scene");
    std::fs::create_dir(&dir).unwrap();
    std::fs::write(t.path().join("secret.bin"), "SECRET-CONTENT ".repeat(20)).unwrap();
    std::fs::write(dir.join("quad.bin"), hand::buffer()).unwrap();
    (t, dir)
}

/// Load the quad from `dir` with its buffer at `uri`, in a thread: a load that hangs fails the test.
fn load_with_uri(dir: &std::path::Path, uri: &str) -> Result<Scene, String> {
    let d = with(|d| d["buffers"][0]["uri"] = json!(uri));
    let p = dir.join("scene.gltf");
    std::fs::write(&p, d.to_string()).unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || tx.send(Scene::load(&p).map(Box::new).map_err(|e| e.to_string())));
    rx.recv_timeout(std::time::Duration::from_secs(20)).expect("the load hung").map(|s| *s)
}

#[test]
fn uris_stay_inside_the_scene_folder() {
    let (t, dir) = scene_dir();
    assert!(load_with_uri(&dir, "quad.bin").is_ok());
    assert!(load_with_uri(&dir, "./sub/../quad.bin").is_err(), "sub does not exist");
    std::fs::create_dir(dir.join("sub")).unwrap();
    assert!(load_with_uri(&dir, "sub/../quad.bin").is_ok(), "a .. that stays inside is fine");
    let secret = t.path().join("secret.bin");
    for (uri, needle) in [
        ("../secret.bin".to_string(), "leaves the scene's folder"),
        ("sub/../../secret.bin".into(), "leaves the scene's folder"),
        ("%2E%2E/secret.bin".into(), "leaves the scene's folder"),
        (secret.display().to_string(), "absolute path"),
        ("/dev/zero".into(), "absolute path"),
        (format!("file://{}", secret.display()), "only data: URIs"),
        ("file:quad.bin".into(), "only data: URIs"),
        ("sub".into(), "directory"),
    ] {
        let e = load_with_uri(&dir, &uri).unwrap_err();
        assert!(e.contains(needle), "{uri}: {e}");
        assert!(!e.contains("SECRET"), "{uri}: the message shows the file: {e}");
        assert_eq!(e.lines().count(), 1);
    }
    #[cfg(unix)]
    {
        // a symlink inside the folder that points out of it
        std::os::unix::fs::symlink(&secret, dir.join("link.bin")).unwrap();
        let e = load_with_uri(&dir, "link.bin").unwrap_err();
        assert!(e.contains("outside the scene's folder") && !e.contains("SECRET"), "{e}");
        // a FIFO is refused, not waited on
        assert!(Command::new("mkfifo").arg(dir.join("fifo.bin")).status().unwrap().success());
        let e = load_with_uri(&dir, "fifo.bin").unwrap_err();
        assert!(e.contains("FIFO"), "{e}");
        // and so is a FIFO or a device named as the scene itself
        let (tx, rx) = std::sync::mpsc::channel();
        let fifo = dir.join("fifo.gltf");
        assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        std::thread::spawn(move || tx.send(Scene::load(&fifo).map(Box::new).map_err(|e| e.to_string())));
        let e = rx.recv_timeout(std::time::Duration::from_secs(20)).expect("the load hung").unwrap_err();
        assert!(e.contains("FIFO"), "{e}");
        let e = Scene::load(std::path::Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(e.contains("device"), "{e}");
    }
}

#[test]
fn an_image_that_is_not_an_image_is_named_without_its_contents() {
    let (_t, dir) = scene_dir();
    std::fs::write(dir.join("tex.png"), "SECRET-CONTENT ".repeat(20)).unwrap();
    let d = with(|d| {
        d["buffers"][0]["uri"] = json!("quad.bin");
        d["images"] = json!([{ "uri": "tex.png" }]);
        d["textures"] = json!([{ "source": 0 }]);
        d["materials"][0]["pbrMetallicRoughness"] = json!({ "baseColorTexture": { "index": 0 } });
    });
    std::fs::write(dir.join("scene.gltf"), d.to_string()).unwrap();
    let e = Scene::load(&dir.join("scene.gltf")).unwrap_err().to_string();
    assert!(e.contains("tex.png") && !e.contains("SECRET"), "{e}");
}
