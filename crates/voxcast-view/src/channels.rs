//! The viewer's side of multi-channel volumes: what the page learns of the channels (names,
//! value ranges, histograms) and how a page's channel styles join the server's scene (the
//! channels' files and their order stay the server's).

use serde_json::json;
use voxcast::channel::ChannelSpec;
use voxcast::{Scene, Volume};

/// The `channels` part of the hello message: per channel its name, value range and
/// histogram (the editor's backdrop); `None` for a single-channel scene.
pub fn hello(scene: &Scene, volume: &Volume) -> Option<serde_json::Value> {
    let specs = scene.channels.as_ref()?;
    let volumes = std::iter::once(volume).chain(volume.extra_channels().iter().map(|c| &**c));
    let channels: Vec<serde_json::Value> = specs
        .iter()
        .zip(volumes)
        .enumerate()
        .map(|(i, (spec, v))| {
            let (min, max, counts) = crate::histogram::histogram(v);
            let range = v.range();
            json!({
                "name": spec.name.clone().unwrap_or_else(|| format!("channel {i}")),
                "range": [range.min, range.max],
                "histogram": {"min": min, "max": max, "counts": counts},
            })
        })
        .collect();
    Some(json!(channels))
}

/// The channels to render: the page's styles (transfer function, visibility, name) on the
/// server's channels. A page cannot add channels, drop them or point them at files.
pub fn for_view(
    server: Option<&[ChannelSpec]>,
    page: Option<&[ChannelSpec]>,
) -> Result<Option<Vec<ChannelSpec>>, String> {
    match (server, page) {
        (_, None) => Ok(server.map(<[ChannelSpec]>::to_vec)),
        (None, Some(_)) => Err("channels: this viewer shows a single-channel volume".into()),
        (Some(server), Some(page)) => {
            if page.len() != server.len() {
                return Err(format!(
                    "channels: {} given, the volume has {}",
                    page.len(),
                    server.len()
                ));
            }
            let other_file = page.iter().zip(server).any(|(p, s)| {
                (p.source.is_some() && p.source != s.source)
                    || (p.channel.is_some() && p.channel != s.channel)
            });
            if other_file {
                return Err(
                    "channels.source: the page restyles channels, it does not choose \
                            their files or order"
                        .into(),
                );
            }
            Ok(Some(
                page.iter()
                    .zip(server)
                    .map(|(p, s)| ChannelSpec {
                        source: s.source.clone(),
                        channel: s.channel,
                        ..p.clone()
                    })
                    .collect(),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(preset: &str) -> ChannelSpec {
        ChannelSpec::new(voxcast::scene::TransferFunctionSpec {
            preset: Some(preset.into()),
            ..Default::default()
        })
    }

    #[test]
    fn a_page_restyles_the_servers_channels_and_nothing_else() {
        let mut server = vec![spec("grayscale"), spec("grayscale")];
        server[1].source = Some("/data/b.tif".into());
        let mut page = vec![spec("viridis"), spec("hot")];
        page[1].visible = false;
        let got = for_view(Some(&server), Some(&page)).unwrap().unwrap();
        assert_eq!(got[0].transfer_function.preset.as_deref(), Some("viridis"));
        assert!(!got[1].visible);
        assert_eq!(got[1].source.as_deref(), Some("/data/b.tif"));
        // Without a page's channels, the server's stand.
        assert_eq!(for_view(Some(&server), None).unwrap(), Some(server.clone()));
        let err = for_view(Some(&server), Some(&page[..1])).unwrap_err();
        assert!(err.contains("1 given, the volume has 2"), "{err}");
        page[0].source = Some("/etc/passwd".into());
        let err = for_view(Some(&server), Some(&page)).unwrap_err();
        assert!(err.contains("does not choose"), "{err}");
        let err = for_view(None, Some(&page)).unwrap_err();
        assert!(err.contains("single-channel"), "{err}");
    }
}
